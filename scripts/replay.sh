#!/usr/bin/env bash
# Publish a recording again with its recorded timing, so that the detector, the tracker and
# a viewer react as they did live (docs/recording.md).
#   scripts/replay.sh FILE.mcap [--rate R] [--loop] [--topics TOPIC ...]
#   scripts/replay.sh out/demo/recordings/01_CHOP_KNIFE.mcap --topics /icub/camera/image_raw \
#       /icub/camera/camera_info /icub/joint_states     # the camera into a fresh detector
# Stop the bridge first when replaying what it publishes (two publishers would interleave).
set -euo pipefail
if [[ $# -eq 0 || " $* " == *" -h "* || " $* " == *" --help "* ]]; then
  sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'
  bin="$(dirname "${BASH_SOURCE[0]}")/../.venv/bin/icub_replay"
  [[ -x "$bin" ]] && { echo; "$bin" --help; }
  [[ $# -eq 0 ]] && exit 2
  exit 0
fi
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
bash "$ROOT/scripts/setup.sh" >&2
exec "$ROOT/.venv/bin/icub_replay" "$@"

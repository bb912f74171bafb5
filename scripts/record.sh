#!/usr/bin/env bash
# Record the running graph's topics to an MCAP file (ROS 2 schemas, CDR messages), the format
# of rosbag2: Foxglove, `ros2 bag info/play` and the rosbags library open it (docs/recording.md).
#   scripts/record.sh [-o FILE.mcap] [TOPIC ...]   all of the graph's topics by default; Ctrl-C stops
#   scripts/record.sh --per-command -o DIR         one file per command, its outcome in the metadata
# Other options (--duration S, --compression zstd, --chunk-size, --flush-period, --metadata K=V):
# scripts/record.sh --help once set up. Default output: out/recordings/<date-time>.mcap.
set -euo pipefail
if [[ " $* " == *" -h "* || " $* " == *" --help "* ]]; then
  sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'
  bin="$(dirname "${BASH_SOURCE[0]}")/../.venv/bin/icub_record"
  [[ -x "$bin" ]] && { echo; "$bin" --help; }
  exit 0
fi
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
bash "$ROOT/scripts/setup.sh" >&2
exec "$ROOT/.venv/bin/icub_record" "$@"

#!/usr/bin/env bash
# Place a tool on the simulated table (optionally at x y yaw), or NONE to clear it, and return
# once the object detector reports it (so a say.sh right after finds it in view), or say why not
# (exit 1). Same message as: ros2 topic pub --once /sim/object std_msgs/msg/String "{data: 'KNIFE'}"
#   scripts/place.sh KNIFE
#   scripts/place.sh HAMMER -0.30 0.05 0.4
#   scripts/place.sh KNIFE --model config/many_to_many.yaml   a model's lexicon (its tools)
#   scripts/place.sh KNIFE --no-wait                           publish and return
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
[[ $# -ge 1 ]] || { echo 'place: usage: scripts/place.sh TOOL [x y [yaw]] | NONE' >&2; exit 2; }
exec "$ROOT/.venv/bin/python" -m icub_graph.user place "$@"

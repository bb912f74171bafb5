#!/usr/bin/env bash
# Place a tool on the simulated table (optionally at x y yaw), or NONE to clear it.
# Same message as: ros2 topic pub --once /sim/object std_msgs/msg/String "{data: 'KNIFE'}"
#   scripts/place.sh KNIFE
#   scripts/place.sh HAMMER -0.30 0.05 0.4
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
[[ $# -ge 1 ]] || { echo 'usage: scripts/place.sh TOOL [x y [yaw]] | NONE' >&2; exit 2; }
exec "$ROOT/.venv/bin/python" -m grounding_net.user_commands place "$@"

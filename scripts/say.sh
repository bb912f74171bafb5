#!/usr/bin/env bash
# Send a verbal command to the running graph and print its status until done or rejected.
# Same message as: ros2 topic pub --once /grounding/command std_msgs/msg/String "{data: 'USE KNIFE'}"
#   scripts/say.sh "USE KNIFE" [--timeout S] [--no-wait] [--json]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
[[ $# -ge 1 ]] || { echo 'say: usage: scripts/say.sh "USE KNIFE" [--timeout S] [--no-wait]' >&2; exit 2; }
exec "$ROOT/.venv/bin/python" -m icub_graph.user say "$@"

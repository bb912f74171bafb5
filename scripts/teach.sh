#!/usr/bin/env bash
# Teach the running robot a new action word, with no restart (the graph started with
# scripts/run_graph.sh --teach). The arm is shown the action with the tool in view, the network
# grows the word's units and learns it with rehearsal, and the grounding node swaps the grown
# model in; the word then works as any other ("TAP HAMMER", and "MAKE HAMMER" its abstract one).
# Same message as: ros2 topic pub --once /grounding/teach std_msgs/msg/String \
#   "{data: '{\"word\": \"TAP\", \"tool\": \"HAMMER\", \"target\": [-0.26, 0.14, 0.03]}'}"
#   scripts/teach.sh TAP HAMMER --target -0.26,0.14,0.03 [--iterative] [--abstract WORD] [--json]
#   scripts/teach.sh WAVE KNIFE --trajectory wave.json   a joint trajectory shown instead of a target:
#       {"joint_names": [...], "points": [{"positions": [...], "time_from_start": 0.4}, ...]}, published
#       as trajectory_msgs/JointTrajectory on /grounding/teach/trajectory ("trajectory": true in the request)
#   scripts/teach.sh --undo        the model before the last lesson serves again
# Exit 0 taught (or undone), 1 refused or failed (the reason is printed), 2 no teacher or no answer.
set -euo pipefail
for arg in "$@"; do  # --help before any setup or start
  if [[ "$arg" == -h || "$arg" == --help ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
[[ $# -ge 1 ]] || { echo 'teach: usage: scripts/teach.sh WORD TOOL --target X,Y,Z [--iterative] [--abstract WORD] | --undo' >&2; exit 2; }
exec "$ROOT/.venv/bin/python" -m icub_graph.user teach "$@"

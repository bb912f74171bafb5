#!/usr/bin/env bash
# Start the four nodes of the graph (icub_bridge, object_detector, head_tracker, grounding_net),
# wait until they are up, and keep them running. Ctrl-C, or any node dying, stops them all,
# each by its own PID. Trains the default model first if there is none.
#   scripts/run_graph.sh [--checkpoint PATH] [--step-period S]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"

CHECKPOINT="${GROUNDING_CHECKPOINT:-}"
STEP_PERIOD="${GROUNDING_STEP_PERIOD:-0.3}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --checkpoint) CHECKPOINT="$2"; shift 2 ;;
    --step-period) STEP_PERIOD="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done

bash "$ROOT/scripts/setup.sh"
CHECKPOINT="$(bash "$ROOT/scripts/ensure_model.sh" "$CHECKPOINT" | tail -n 1)"
echo "run_graph: model $CHECKPOINT"

LOG_DIR="${GRAPH_LOG_DIR:-$ROOT/out/logs}"
mkdir -p "$LOG_DIR"
pids=()
start_node() {
  local name="$1"; shift
  "$ROOT/.venv/bin/$name" "$@" >"$LOG_DIR/$name.log" 2>&1 &
  pids+=("$!")
  echo "run_graph: started $name (pid $!, log $LOG_DIR/$name.log)"
}
stop_all() {
  trap - INT TERM EXIT
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
  done
  wait 2>/dev/null || true
  echo "run_graph: stopped"
}
trap stop_all INT TERM EXIT

# The arm reaches each set-point in two thirds of a network step and settles in the last
# third, so the joints the next step reads are the set-point (within about 0.005 rad), as
# the network's own output was when it was trained closed loop.
ARM_MOVE_TIME="$(awk -v p="$STEP_PERIOD" 'BEGIN { printf "%.4f", p * 2 / 3 }')"
start_node icub_bridge --ros-args -p arm_move_time:="$ARM_MOVE_TIME"
start_node object_detector
start_node head_tracker
start_node grounding_net --ros-args -p checkpoint:="$CHECKPOINT" -p step_period:="$STEP_PERIOD"

if ! "$ROOT/.venv/bin/python" -m grounding_net.user_commands wait-graph \
     icub_bridge object_detector head_tracker grounding_net --timeout 60; then
  echo "run_graph: the graph did not come up; see $LOG_DIR" >&2
  exit 1
fi
echo "run_graph: graph is up (ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}); try: scripts/place.sh KNIFE; scripts/say.sh \"USE KNIFE\""
[[ -n "${GRAPH_READY_FILE:-}" ]] && touch "$GRAPH_READY_FILE"

# Returns as soon as any node exits; the EXIT trap then stops the rest.
wait -n "${pids[@]}" || true
echo "run_graph: a node exited; stopping the graph" >&2
exit 1

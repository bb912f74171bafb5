#!/usr/bin/env bash
# Start the nodes of the graph (python -m icub_ros.graph nodes: icub_bridge, object_detector,
# head_tracker, grounding_net), each with config/graph.yaml, wait until they are up, and keep
# them running. A node that dies is restarted, as a launch file's respawn would: after a
# backoff (1 s, doubling to 30 s; reset once a node has run 60 s), at most --max-restarts times
# per node, each restart logged; a node past its restarts stops the graph (exit 1). A node
# that exits 0 was stopped on purpose and is not restarted. Ctrl-C or SIGTERM stops every node
# by its own PID (exit 0). Trains the default model first if there is none.
#   scripts/run_graph.sh [--checkpoint PATH] [--model YAML] [--step-period S] [--log-level LEVEL]
#                        [--params-file YAML] [--max-restarts N] [--no-setup] [--sim-time]
#   --model          a model's params file (config/many_to_many.yaml: its checkpoint, data set
#                    and lexicon), layered on config/graph.yaml before --params-file
#   --log-level      debug, info (default), warn, error or fatal: passed to every node
#   --params-file    a user's YAML layered on top of config/graph.yaml
#   --max-restarts   restarts allowed per node (default 5; 0: a death stops the graph)
#   --no-setup       skip scripts/setup.sh (the venv is already installed)
#   --sim-time       every node on the bridge's /clock (use_sim_time:=true)
# Environment: GRAPH_LOG_DIR (logs, default out/logs), GRAPH_READY_FILE (touched once up).
# The bridge and the network run at real-time priority (SCHED_FIFO 40) where the machine permits
# it, on one machine (LOCALHOST discovery); ICUB_ROS_REALTIME_PRIORITY=N picks another, 0 none.
set -euo pipefail
for arg in "$@"; do  # --help before any setup or start
  if [[ "$arg" == -h || "$arg" == --help ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"

CHECKPOINT="${GROUNDING_CHECKPOINT:-}"
STEP_PERIOD="${GROUNDING_STEP_PERIOD:-0.3}"
LOG_LEVEL=info
USER_PARAMS=""
MODEL_PARAMS=""
MAX_RESTARTS=5
SETUP=1
SIM_TIME=false
while [[ $# -gt 0 ]]; do
  case "$1" in
    --checkpoint) CHECKPOINT="$2"; shift 2 ;;
    --step-period) STEP_PERIOD="$2"; shift 2 ;;
    --log-level) LOG_LEVEL="$2"; shift 2 ;;
    --params-file) USER_PARAMS="$2"; shift 2 ;;
    --model) MODEL_PARAMS="$2"; shift 2 ;;
    --max-restarts) MAX_RESTARTS="$2"; shift 2 ;;
    --no-setup) SETUP=0; shift ;;
    --sim-time) SIM_TIME=true; shift ;;
    *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
case "$LOG_LEVEL" in
  debug|info|warn|error|fatal|DEBUG|INFO|WARN|ERROR|FATAL) ;;
  *) echo "run_graph: --log-level must be debug, info, warn, error or fatal, not '$LOG_LEVEL'" >&2; exit 2 ;;
esac
[[ "$MAX_RESTARTS" =~ ^[0-9]+$ ]] || { echo "run_graph: --max-restarts needs a count, not '$MAX_RESTARTS'" >&2; exit 2; }
[[ -z "$USER_PARAMS" || -f "$USER_PARAMS" ]] || { echo "run_graph: no params file $USER_PARAMS" >&2; exit 2; }
[[ -z "$MODEL_PARAMS" || -f "$MODEL_PARAMS" ]] || { echo "run_graph: no model params file $MODEL_PARAMS" >&2; exit 2; }

[[ "$SETUP" == 1 ]] && bash "$ROOT/scripts/setup.sh"
if [[ -n "$MODEL_PARAMS" ]]; then  # the model's checkpoint (unless --checkpoint) and the data set it must fit
  mapfile -t MODEL < <("$ROOT/.venv/bin/python" -c 'import sys, yaml
p = yaml.safe_load(open(sys.argv[1]))["/**/grounding_net"]["ros__parameters"]
print(p["checkpoint"]); print(p["dataset"])' "$MODEL_PARAMS")
  CHECKPOINT="${CHECKPOINT:-${MODEL[0]}}"
  export GROUNDING_DATASET="${MODEL[1]}"
fi
CHECKPOINT="$(bash "$ROOT/scripts/ensure_model.sh" "$CHECKPOINT" | tail -n 1)"
echo "run_graph: model $CHECKPOINT"
PY="$ROOT/.venv/bin/python"
PARAMS="$("$PY" -m icub_ros.graph params-file)"
mapfile -t NODES < <("$PY" -m icub_ros.graph nodes)

LOG_DIR="${GRAPH_LOG_DIR:-$ROOT/out/logs}"
mkdir -p "$LOG_DIR"
BACKOFF_FIRST_S=1
BACKOFF_MAX_S=30
HEALTHY_AFTER_S=60
declare -A PID STARTED RESTARTS BACKOFF
# The arm reaches each set-point in two thirds of a network step and settles in the last
# third, so the joints the next step reads are the set-point, as the network's own output
# was when it was trained closed loop.
ARM_MOVE_TIME="$(awk -v p="$STEP_PERIOD" 'BEGIN { printf "%.4f", p * 2 / 3 }')"

node_args() {
  local args=(--ros-args --params-file "$PARAMS")
  [[ -n "$MODEL_PARAMS" ]] && args+=(--params-file "$MODEL_PARAMS")
  [[ -n "$USER_PARAMS" ]] && args+=(--params-file "$USER_PARAMS")
  args+=(--log-level "$LOG_LEVEL" -p "use_sim_time:=$SIM_TIME")
  case "$1" in
    icub_bridge) args+=(-p "arm_move_time:=$ARM_MOVE_TIME") ;;
    grounding_net) args+=(-p "checkpoint:=$CHECKPOINT" -p "step_period:=$STEP_PERIOD") ;;
  esac
  printf '%s\n' "${args[@]}"
}
start_node() {
  local name="$1" args
  mapfile -t args < <(node_args "$name")
  "$ROOT/.venv/bin/$name" "${args[@]}" >>"$LOG_DIR/$name.log" 2>&1 &
  PID[$name]=$!
  STARTED[$name]=$SECONDS
  echo "run_graph: started $name (pid $!, log $LOG_DIR/$name.log)"
}

stopping=0
stop_all() {
  stopping=1
  trap '' INT TERM  # a second Ctrl-C while stopping changes nothing: the stop is bounded
  local name pid
  for name in "${NODES[@]}"; do
    pid="${PID[$name]:-}"
    [[ -n "$pid" ]] && kill -INT "$pid" 2>/dev/null || true
  done
  for name in "${NODES[@]}"; do
    pid="${PID[$name]:-}"
    [[ -z "$pid" ]] && continue
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "run_graph: $name (pid $pid) did not stop in 10 s; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  done
  wait 2>/dev/null || true
  echo "run_graph: stopped"
}
on_signal() { stop_all; exit 0; }
trap on_signal INT TERM
trap 'if [[ $stopping == 0 ]]; then stop_all; fi' EXIT

for name in "${NODES[@]}"; do
  RESTARTS[$name]=0
  BACKOFF[$name]=$BACKOFF_FIRST_S
  : >"$LOG_DIR/$name.log"  # a fresh log per run; restarts append to it
  start_node "$name"
done

if ! "$PY" -m grounding_net.user_commands wait-graph "${NODES[@]}" --timeout 60; then
  echo "run_graph: the graph did not come up; see $LOG_DIR" >&2
  exit 1
fi
echo "run_graph: graph is up (ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}); try: scripts/place.sh KNIFE; scripts/say.sh \"USE KNIFE\""
[[ -n "${GRAPH_READY_FILE:-}" ]] && touch "$GRAPH_READY_FILE"

# Supervise: `wait -n -p` returns when any node exits (or a signal arrives: the trap runs).
while true; do
  dead=""
  status=0
  # (stderr off: bash's own "Killed" job notice; the restart line below says it better)
  { wait -n -p dead "${PID[@]}" || status=$?; } 2>/dev/null
  [[ $stopping == 1 ]] && exit 0
  [[ -z "$dead" ]] && continue
  for name in "${NODES[@]}"; do
    [[ "${PID[$name]:-}" == "$dead" ]] || continue
    ran=$((SECONDS - STARTED[$name]))
    if ((status == 0)); then
      # A clean exit is a stop on purpose (the node's own SIGINT or SIGTERM), not a death.
      echo "run_graph: $name stopped (status 0) after $ran s; not restarted"
      unset "PID[$name]"
      if ((${#PID[@]} == 0)); then echo "run_graph: every node has stopped"; stopping=1; exit 0; fi
      continue
    fi
    if ((ran >= HEALTHY_AFTER_S)); then BACKOFF[$name]=$BACKOFF_FIRST_S; fi
    if ((RESTARTS[$name] >= MAX_RESTARTS)); then
      echo "run_graph: $name exited (status $status) after $ran s, and has been restarted" \
           "${RESTARTS[$name]} times (--max-restarts $MAX_RESTARTS); stopping the graph; see $LOG_DIR/$name.log" >&2
      exit 1
    fi
    RESTARTS[$name]=$((RESTARTS[$name] + 1))
    echo "run_graph: $name exited (status $status) after $ran s; restart ${RESTARTS[$name]} of" \
         "$MAX_RESTARTS in ${BACKOFF[$name]} s" >&2
    echo "--- run_graph: restart ${RESTARTS[$name]} of $name ($(date -Is)) ---" >>"$LOG_DIR/$name.log"
    sleep "${BACKOFF[$name]}" & wait $! || true
    [[ $stopping == 1 ]] && exit 0
    BACKOFF[$name]=$((BACKOFF[$name] * 2 > BACKOFF_MAX_S ? BACKOFF_MAX_S : BACKOFF[$name] * 2))
    start_node "$name"
  done
done

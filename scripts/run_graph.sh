#!/usr/bin/env bash
# Start the nodes of the graph (python -m icub_ros.graph nodes: icub_bridge, object_detector,
# head_tracker, grounding_net), each with config/graph.yaml, wait until they are up, and keep
# them running. A node that dies is restarted, as a launch file's respawn would: after a
# backoff (1 s, doubling to 30 s; reset once a node has run 60 s), at most --max-restarts times
# per node, each restart logged; a node past its restarts stops the graph (exit 1). A node
# that exits 0 was stopped on purpose and is not restarted. Ctrl-C or SIGTERM stops every node
# by its own PID (exit 0). Trains the default model first if there is none. A thin wrapper over
# the graph harness (python -m icub_graph.run: icub_graph.supervisor, icub_graph.launch).
#   scripts/run_graph.sh [--checkpoint PATH] [--model YAML] [--step-period S] [--log-level LEVEL]
#                        [--params-file YAML] [--max-restarts N] [--no-setup] [--sim-time]
#   --checkpoint     a checkpoint (.pt); a taught one (model.dataset.json beside it) runs with
#                    its data set, every word taught so far
#   --model          a model's params file (config/many_to_many.yaml: its checkpoint, data set
#                    and lexicon), layered on config/graph.yaml before --params-file; or a .pt
#   --log-level      debug, info (default), warn, error or fatal: passed to every node
#   --params-file    a user's YAML layered on top of config/graph.yaml
#   --max-restarts   restarts allowed per node (default 5; 0: a death stops the graph)
#   --no-setup       skip scripts/setup.sh (the venv is already installed)
#   --sim-time       every node on the bridge's /clock (use_sim_time:=true)
#   --step-period    the network's step (default: the runner's, 0.3 s); the bridge's arm moves in
#                    two thirds of it (icub_graph.timing)
#   --robot real     a real iCub through yarp-devices-ros2: icub_real_adapter in the bridge's place,
#                    with config/real_icub.yaml; ROS_AUTOMATIC_DISCOVERY_RANGE is left as the user
#                    set it (the robot is on another host); docs/real_icub.md
#   scripts/run_graph.sh --robot real [--params-file lab.yaml]
#   --teach          also word_teacher: words taught live with scripts/teach.sh go into a working
#                    copy of the model under ICUB_TEACH_DIR (default ~/.local/share/icub_grounding/
#                    taught/); the next --teach starts from it, taught words and all (docs/teaching.md)
# Environment: GRAPH_LOG_DIR (logs, default out/logs), GRAPH_READY_FILE (touched once up).
# The bridge and the network run at real-time priority (SCHED_FIFO 40) where the machine permits
# it, on one machine (LOCALHOST discovery); ICUB_ROS_REALTIME_PRIORITY=N picks another, 0 none.
set -euo pipefail
for arg in "$@"; do  # --help before any setup or start
  if [[ "$arg" == -h || "$arg" == --help ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"  # sees --robot real: discovery is then the user's
cd "$ROOT"
args=()
setup=1
for arg in "$@"; do
  if [[ "$arg" == --no-setup ]]; then setup=0; else args+=("$arg"); fi
done
[[ "$setup" == 1 ]] && bash "$ROOT/scripts/setup.sh"
exec "$ROOT/.venv/bin/python" -m icub_graph.run "${args[@]}"

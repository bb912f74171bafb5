#!/usr/bin/env bash
# The main job, from a fresh clone: setup, a trained model (trained here if none is shipped),
# the four-node graph, then commands carried out live by the simulated iCub.
#   scripts/demo.sh                       a tour: 8 basic and abstract commands from the lexicon
#   scripts/demo.sh "USE HAMMER" KNIFE    one command of yours, with the tool you choose in view
#   scripts/demo.sh --view [...]          the same, with the live viewer page (port VIEW_PORT,
#                                         8080 by default); the graph stays up until Ctrl-C
#   scripts/demo.sh --record [...]        also records each command to its own MCAP file in
#                                         out/demo/recordings/ (docs/recording.md), with the
#                                         command and its outcome in the file's metadata
#   scripts/demo.sh --model YAML [...]    another model: its params file (config/many_to_many.yaml:
#                                         checkpoint, data set, lexicon; scripts/run_graph.sh --model)
# For each command it prints what the robot did (the nearest trained action by DTW) and saves
# what the iCub saw and the executed joint trajectory against the trained one in out/demo/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
OUT="${DEMO_OUT:-$ROOT/out/demo}"
LOG_DIR="${DEMO_LOG_DIR:-$ROOT/out/logs}"
VIEW=0
RECORD=0
MODEL_PARAMS=""
words=()
while [[ $# -gt 0 ]]; do
  if [[ "$1" == --view ]]; then VIEW=1; elif [[ "$1" == --record ]]; then RECORD=1
  elif [[ "$1" == --model ]]; then
    [[ $# -ge 2 ]] || { echo "demo: --model needs a params file (config/many_to_many.yaml)" >&2; exit 2; }
    MODEL_PARAMS="$2"; shift
  else words+=("$1"); fi
  shift
done
[[ -z "$MODEL_PARAMS" || -f "$MODEL_PARAMS" ]] || { echo "demo: no model params file $MODEL_PARAMS" >&2; exit 2; }
model_args=()
[[ -n "$MODEL_PARAMS" ]] && model_args=(--model "$MODEL_PARAMS")
set -- "${words[@]}"
pairs=()
if [[ $# -ge 1 ]]; then pairs+=("$1=${2:-}"); fi

bash "$ROOT/scripts/setup.sh"
# The command's words and the tool are checked against the lexicon before anything starts.
"$ROOT/.venv/bin/python" -m icub_tools.demo --check "${model_args[@]}" "${pairs[@]}"
# A checkpoint that fits the model's lexicon (trained here if none does), before the graph's wait.
CHECKPOINT="$("$ROOT/.venv/bin/python" -m icub_graph.model ensure "${model_args[@]}" | tail -n 1)"
mkdir -p "$OUT" "$LOG_DIR"

ready="$(mktemp -u)"
GRAPH_READY_FILE="$ready" GRAPH_LOG_DIR="$LOG_DIR" \
  bash "$ROOT/scripts/run_graph.sh" --no-setup --checkpoint "$CHECKPOINT" "${model_args[@]}" \
  >"$LOG_DIR/run_graph.log" 2>&1 &
GRAPH_PID=$!
stop_graph() {
  trap - EXIT INT TERM
  # TERM, not INT: a background job of a script ignores SIGINT.
  [[ -n "${VIEWER_PID:-}" ]] && { kill -TERM "$VIEWER_PID" 2>/dev/null || true; wait "$VIEWER_PID" 2>/dev/null || true; }
  # The recorder first: SIGINT closes the file in progress (summary, footer).
  [[ -n "${RECORDER_PID:-}" ]] && { kill -INT "$RECORDER_PID" 2>/dev/null || true; wait "$RECORDER_PID" 2>/dev/null || true; }
  kill -TERM "$GRAPH_PID" 2>/dev/null || true
  wait "$GRAPH_PID" 2>/dev/null || true
  rm -f "$ready"
  echo "demo: graph stopped"
}
trap stop_graph EXIT INT TERM
echo "demo: starting the graph (pid $GRAPH_PID, logs in $LOG_DIR)"
for _ in $(seq 900); do
  [[ -f "$ready" ]] && break
  if ! kill -0 "$GRAPH_PID" 2>/dev/null; then
    echo "demo: the graph did not start:" >&2; tail -n 20 "$LOG_DIR/run_graph.log" >&2; exit 1
  fi
  sleep 0.1
done
[[ -f "$ready" ]] || { echo "demo: the graph is not up after 90 s" >&2; exit 1; }
if [[ $VIEW == 1 ]]; then
  viewer_params=()  # a model's YAML may give the viewer its lexicon and data set (/**/icub_viewer)
  [[ -n "$MODEL_PARAMS" ]] && viewer_params=(--params-file "$MODEL_PARAMS")
  "$ROOT/.venv/bin/icub_viewer" --ros-args -p port:="${VIEW_PORT:-8080}" "${viewer_params[@]}" \
    >"$LOG_DIR/icub_viewer.log" 2>&1 &
  VIEWER_PID=$!
  for _ in $(seq 300); do grep -q "viewer at" "$LOG_DIR/icub_viewer.log" && break; sleep 0.1; done
  grep -o "viewer at http://[^ ]*" "$LOG_DIR/icub_viewer.log" | sed 's/^/demo: /' \
    || { echo "demo: the viewer did not start:" >&2; tail -n 5 "$LOG_DIR/icub_viewer.log" >&2; exit 1; }
fi
if [[ $RECORD == 1 ]]; then
  recorder_ready="$(mktemp -u)"
  "$ROOT/.venv/bin/icub_record" --per-command -o "$OUT/recordings" --ready-file "$recorder_ready" \
    >"$LOG_DIR/icub_record.log" 2>&1 &
  RECORDER_PID=$!
  for _ in $(seq 300); do [[ -f "$recorder_ready" ]] && break; sleep 0.1; done
  [[ -f "$recorder_ready" ]] || { echo "demo: the recorder did not start:" >&2; tail -n 5 "$LOG_DIR/icub_record.log" >&2; exit 1; }
  rm -f "$recorder_ready"  # it was touched once its readers had matched every publisher
  echo "demo: recording each command to $OUT/recordings/"
fi
echo "demo: graph up; commands:"
"$ROOT/.venv/bin/python" -m icub_tools.demo --out "$OUT" "${model_args[@]}" "${pairs[@]}"
echo "demo: pictures in $OUT"
if [[ $RECORD == 1 ]]; then
  sleep 1  # the last command's tail (the arm going home) goes into its file
  kill -INT "$RECORDER_PID" 2>/dev/null || true
  wait "$RECORDER_PID" 2>/dev/null || true
  RECORDER_PID=
  grep "^icub_record: wrote" "$LOG_DIR/icub_record.log" | sed 's/^icub_record:/demo:/' || true
fi
if [[ $VIEW == 1 ]]; then
  echo "demo: the viewer and the graph stay up for your own commands; Ctrl-C stops them"
  wait "$VIEWER_PID" || true
fi

#!/usr/bin/env bash
# Latency of the live graph, one JSON line: command -> first arm set-point, network step time,
# joint state -> set-point. Starts its own graph (run_graph.sh) and stops it by PID.
#   scripts/bench_graph.sh [--repeats N] [--publisher-per-command]
#   scripts/bench_graph.sh --viewer [--rounds R] [--repeats N] [--browser-niceness K] [--idle-class]
#       [--on node|camera-subscriber|busy-loop [--duty D]]   joint-state rate and command latency with the
#       viewer (node + a headless Chromium tab, or a stand-in) off and on, alternating, one run
#   .venv/bin/python -m icub_tools.bench_pool RUN.json...   several --viewer runs read as one
set -euo pipefail
case "${1:-}" in -h|--help) sed -n '2,8p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
LOG_DIR="${BENCH_LOG_DIR:-$ROOT/out/logs-bench}"
bench=(-m icub_tools.graph_bench)
if [[ "${1:-}" == --viewer ]]; then shift; bench=(-m icub_tools.viewer_bench --log-dir "$LOG_DIR"); fi
mkdir -p "$LOG_DIR"
bash "$ROOT/scripts/setup.sh" >&2
ready="$(mktemp -u)"
GRAPH_READY_FILE="$ready" GRAPH_LOG_DIR="$LOG_DIR" bash "$ROOT/scripts/run_graph.sh" --no-setup >"$LOG_DIR/run_graph.log" 2>&1 &
GRAPH_PID=$!
stop_graph() { trap - EXIT INT TERM; kill -TERM "$GRAPH_PID" 2>/dev/null || true; wait "$GRAPH_PID" 2>/dev/null || true; rm -f "$ready"; }
trap stop_graph EXIT INT TERM
for _ in $(seq 900); do
  [[ -f "$ready" ]] && break
  kill -0 "$GRAPH_PID" 2>/dev/null || { tail -n 20 "$LOG_DIR/run_graph.log" >&2; exit 1; }
  sleep 0.1
done
"$ROOT/.venv/bin/python" "${bench[@]}" "$@"

#!/usr/bin/env bash
# The live viewer page of a running graph (start the graph with scripts/run_graph.sh first):
#   scripts/view.sh [--port N] [--host ADDR]    then open the URL it prints
# Serves on 127.0.0.1:8080 by default; --port 0 picks a free port. --host serves on another
# address of yours (anyone who can reach it can command the robot). Ctrl-C stops it.
set -euo pipefail
usage() { sed -n '2,5p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
HOST=127.0.0.1
PORT=8080
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --port|--host)
      [[ $# -ge 2 ]] || { echo "view: $1 needs a value (try --help)" >&2; exit 2; }
      if [[ "$1" == --port ]]; then PORT="$2"; else HOST="$2"; fi
      shift 2 ;;
    *) echo "view: unknown option $1 (try --help)" >&2; exit 2 ;;
  esac
done
[[ "$PORT" =~ ^[0-9]+$ ]] || { echo "view: --port must be a number, got '$PORT'" >&2; exit 2; }
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$ROOT/scripts/setup.sh"
exec "$ROOT/.venv/bin/icub_viewer" --ros-args -p host:="$HOST" -p port:="$PORT"

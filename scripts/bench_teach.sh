#!/usr/bin/env bash
# Teaching measured live, one JSON line: the graph (run_graph.sh --teach, a temporary teaching
# folder) is taught TAP HAMMER and POKE NAIL (a new abstract word, PRESS); the new commands are
# said N times each, the trained ones before and after; the null learns the same recordings
# without rehearsal. Progress on stderr. About 15 minutes with the defaults.
#   scripts/bench_teach.sh [--trials N] [--old K] [--log-dir DIR]
# Runs on its own ROS_DOMAIN_ID (BENCH_DOMAIN_ID, default 96) so it does not talk to a user's graph.
set -euo pipefail
for arg in "$@"; do  # --help before any setup or start
  if [[ "$arg" == -h || "$arg" == --help ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$ROOT/scripts/setup.sh" >&2
"$ROOT/.venv/bin/python" -m icub_graph.model ensure >/dev/null
export ROS_DOMAIN_ID="${BENCH_DOMAIN_ID:-96}"
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m icub_tools.teach_bench "$@"

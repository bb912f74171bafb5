#!/usr/bin/env bash
# Soak the supervised graph (scripts/run_graph.sh): N random valid and invalid commands
# (default 200) with random tool placements, each valid command said right after its
# placement. Progress on stderr; one JSON line at the end: commands, done, wrong, unanswered,
# aborted, crashes, restarts, duration_s. Exit 1 unless 0 wrong, 0 unanswered and 0 crashes.
#   scripts/soak.sh [--commands N] [--seed S] [--invalid-fraction F] [--log-dir DIR]
# Runs on its own ROS_DOMAIN_ID (SOAK_DOMAIN_ID, default 97) so it does not talk to a user's graph.
set -euo pipefail
for arg in "$@"; do  # --help before any setup or start
  if [[ "$arg" == -h || "$arg" == --help ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$ROOT/scripts/setup.sh" >&2
"$ROOT/.venv/bin/python" -m icub_graph.model ensure >/dev/null
export ROS_DOMAIN_ID="${SOAK_DOMAIN_ID:-97}"
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m icub_tools.soak "$@"

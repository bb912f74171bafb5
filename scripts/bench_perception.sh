#!/usr/bin/env bash
# Perception benchmark: detector accuracy and speed on rendered frames, tracker settling time
# in a simulated-time closed loop. Prints one JSON line (see icub_tools/perception_bench.py).
# Extra arguments go to the benchmark (--placements N, --seed S, ...).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$ROOT/scripts/setup.sh" >&2
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m icub_tools.perception_bench "$@"

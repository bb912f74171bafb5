#!/usr/bin/env bash
# Training speed: one JSON line for a fixed 25-seed, 3-stage, 2,000-epoch run (no early stop).
# Extra arguments go to the benchmark (e.g. --threads 2, --preset paper, --data PATH).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
exec python -m grounding_lab.bench "$@"

#!/usr/bin/env bash
# Records the training data set from the simulated iCub: data/dataset_v1.json and the figure
# data/trajectories.png (format: docs/dataset.md). Deterministic: a second run writes the same
# bytes. Extra arguments go to `python -m icub_sim.dataset` (--lexicon, --output, --figure).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m icub_sim.dataset "$@"

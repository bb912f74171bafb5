#!/usr/bin/env bash
# Make sure a trained checkpoint for the current lexicon exists at the given path:
# builds the dataset if missing, trains the default preset if the checkpoint is missing or
# was made for another lexicon.
#   scripts/ensure_model.sh [CHECKPOINT]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
CHECKPOINT="${1:-$ROOT/runs/default/checkpoint.pt}"
[[ -f data/dataset_v1.json ]] || bash scripts/make_dataset.sh
if "$ROOT/.venv/bin/python" - "$CHECKPOINT" <<'PY'
import sys
from grounding_net import checkpoint
from grounding_net.data import load_dataset
try:
    checkpoint.read(sys.argv[1], load_dataset('data/dataset_v1.json')['lexicon'])
except checkpoint.CheckpointError as err:
    print(f'ensure_model: {err}; training one', file=sys.stderr)
    sys.exit(1)
PY
then
  echo "ensure_model: using $CHECKPOINT"
else
  "$ROOT/.venv/bin/grounding_train" --preset default --seeds 25 --out "$(dirname "$CHECKPOINT")"
fi

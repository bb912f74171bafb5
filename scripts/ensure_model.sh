#!/usr/bin/env bash
# Print the path of a trained checkpoint that fits the current lexicon (last line of output):
# the given one, else the shipped models/default.pt, else runs/default/checkpoint.pt, trained
# here with the default preset if none fits. Builds the dataset first if it is missing.
#   scripts/ensure_model.sh [CHECKPOINT]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
[[ -f data/dataset_v1.json ]] || bash scripts/make_dataset.sh >&2
fits() {
  "$ROOT/.venv/bin/python" - "$1" <<'PY'
import sys
from grounding_lab import checkpoint
from grounding_lab.data import load_dataset
try:
    checkpoint.read(sys.argv[1], load_dataset('data/dataset_v1.json')['lexicon'])
except checkpoint.CheckpointError as err:
    print(f'ensure_model: {err}', file=sys.stderr)
    sys.exit(1)
PY
}
candidates=("${1:-}" "$ROOT/models/default.pt" "$ROOT/runs/default/checkpoint.pt")
for candidate in "${candidates[@]}"; do
  if [[ -n "$candidate" && -f "$candidate" ]] && fits "$candidate"; then
    echo "$candidate"; exit 0
  fi
done
echo "ensure_model: training the default preset (25 seeds) into runs/default" >&2
"$ROOT/.venv/bin/grounding_train" --preset default --seeds 25 --out "$ROOT/runs/default" >&2
echo "$ROOT/runs/default/checkpoint.pt"

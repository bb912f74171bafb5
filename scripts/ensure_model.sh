#!/usr/bin/env bash
# Print the path of a trained checkpoint that fits the current lexicon (last line of output):
# the given one, else the shipped models/default.pt, else runs/default/checkpoint.pt, trained
# here with the default preset if none fits. Builds the dataset first if it is missing.
# The live node reads the weights exported beside it (CHECKPOINT with .npz, grounding_lab.numpy_net);
# they are (re)written here when missing or older than the checkpoint.
#   scripts/ensure_model.sh [CHECKPOINT]
# GROUNDING_DATASET: the data set (and so the lexicon) the checkpoint must fit (default
# data/dataset_v1.json; scripts/run_graph.sh --model sets it from the model's params file).
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0
fi
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
DATASET="${GROUNDING_DATASET:-data/dataset_v1.json}"
[[ -f data/dataset_v1.json ]] || bash scripts/make_dataset.sh >&2
[[ -f "$DATASET" ]] || { echo "ensure_model: no data set $DATASET" >&2; exit 1; }
export_if_stale() {
  local npz="${1%.*}.npz"
  if [[ ! -f "$npz" || "$npz" -ot "$1" ]]; then
    "$ROOT/.venv/bin/python" -m grounding_lab.checkpoint export "$1" >&2
  fi
}
fits() {
  "$ROOT/.venv/bin/python" - "$1" "$DATASET" <<'PY'
import sys
from grounding_lab import checkpoint
from grounding_lab.data import load_dataset
try:
    checkpoint.read(sys.argv[1], load_dataset(sys.argv[2])['lexicon'])
except checkpoint.CheckpointError as err:
    print(f'ensure_model: {err}', file=sys.stderr)
    sys.exit(1)
PY
}
RUN="$ROOT/runs/$(basename "$DATASET" .json)"
[[ "$DATASET" == data/dataset_v1.json ]] && RUN="$ROOT/runs/default"
candidates=("${1:-}" "$ROOT/models/default.pt" "$RUN/checkpoint.pt")
for candidate in "${candidates[@]}"; do
  if [[ -n "$candidate" && -f "$candidate" ]] && fits "$candidate"; then
    export_if_stale "$candidate"; echo "$candidate"; exit 0
  fi
done
echo "ensure_model: training the default preset (25 seeds) on $DATASET into $RUN" >&2
"$ROOT/.venv/bin/grounding_train" --preset default --seeds 25 --data "$DATASET" --out "$RUN" >&2
export_if_stale "$RUN/checkpoint.pt"
echo "$RUN/checkpoint.pt"

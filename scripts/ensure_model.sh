#!/usr/bin/env bash
# Print the path of a trained checkpoint that fits the model's lexicon (last line of output):
# the given one, else the shipped models/default.pt, else runs/default/checkpoint.pt, trained
# here with the default preset if none fits. Builds the dataset first if it is missing.
# The live node reads the weights exported beside it (CHECKPOINT with .npz, grounding_lab.numpy_net);
# they are (re)written here when missing or older than the checkpoint (icub_graph.model).
#   scripts/ensure_model.sh [CHECKPOINT] [--model YAML]
# --model: a model's params file (config/many_to_many.yaml): its checkpoint and the data set it must fit.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m icub_graph.model ensure "$@"

#!/usr/bin/env bash
# Reproduce the network results: setup, dataset (only if data/dataset_v1.json is missing),
# 25-seed three-stage training for the `default` and `paper` presets, evaluation, and the
# report + metrics.json under results/. A few minutes on a 2-core machine.
#
#   scripts/reproduce.sh                 # full: 25 seeds, up to 10,000 epochs per stage
#   scripts/reproduce.sh --quick         # CI: 3 seeds, 300 epochs, into runs/quick (seconds)
#   scripts/reproduce.sh --out DIR       # write the results somewhere else
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"

quick=0
out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=1 ;;
    --out) out="$2"; shift ;;
    *) echo "reproduce.sh: unknown argument $1 (use --quick, --out DIR)" >&2; exit 2 ;;
  esac
  shift
done
if [[ "$quick" == 1 ]]; then
  out="${out:-runs/quick}"; train_args=(--seeds 3 --max-epochs 300 --quiet)
else
  out="${out:-results}"; train_args=(--seeds 25)
fi

bash scripts/setup.sh
[[ -f data/dataset_v1.json ]] || bash scripts/make_dataset.sh

mkdir -p "$out"
for preset in default paper; do
  run="$out/runs/$preset"
  echo "== $preset: training into $run"
  grounding_train --preset "$preset" --out "$run" "${train_args[@]}"
  echo "== $preset: evaluating"
  grounding_evaluate "$run"
  mkdir -p "$out/$preset"
  cp "$run"/report.md "$run"/evaluation.json "$run"/metrics.json "$run"/*.png "$out/$preset/"
done
python -m grounding_lab.summary "$out" default paper
echo "== wrote $out/report.md and $out/metrics.json"

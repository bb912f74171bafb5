#!/usr/bin/env bash
# Model families on the many-to-many lexicon grown to more tools (grounding_lab.grown: the 12
# recorded actions, new tools that each afford one iterative and one non-iterative of them), held
# out (leave-one-out, two tools' abstract commands), into results/generalisation/models/many_to_many_N/,
# then results/generalisation/report.md again. One Ray task per model and size, with a progress line;
# tasks already done are skipped. These points take longer than the 6-tool ones (generalise.sh).
#
#   scripts/grown_models.sh                                   # 12, 24 and 48 tools, transfer with a 40-unit generator, 10 seeds
#   scripts/grown_models.sh --sizes 48 --models jordan,transfer:hidden=40,jordan_matched \
#       --seeds 5 --splits tool_pairs --max-epochs 3000 --fold-epochs 500     # jordan and its size control
#   scripts/grown_models.sh --quick                           # CI size (12 tools, 3 seeds, 300 epochs) into runs/grown_quick
#   scripts/grown_models.sh --address auto                    # on a running Ray cluster (docs/sweeps.md)
#
# Options: --sizes LIST, --models LIST (NAME or NAME:KEY=VALUE, docs/models.md), --seeds N,
# --splits LIST, --max-epochs N (the full run's cap per stage; default the preset's 10,000),
# --fold-epochs N (the held-out folds' stage III cap), --out DIR, --quick, --address ADDR, --workers N.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
sizes=12,24,48; model_list=transfer:hidden=40; seeds=10; splits=loo,tool_pairs; out=""; quick=0; extra=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=1 ;;
    --sizes|--models|--seeds|--splits|--max-epochs|--fold-epochs|--out|--address|--workers)
      [[ $# -ge 2 && -n "$2" ]] || { echo "grown_models.sh: $1 needs a value" >&2; exit 2; }
      case "$1" in
        --sizes) sizes="$2" ;; --models) model_list="$2" ;; --seeds) seeds="$2" ;; --splits) splits="$2" ;;
        --out) out="$2" ;; *) extra+=("$1" "$2") ;;
      esac
      shift ;;
    *) echo "grown_models.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
[[ "$sizes" =~ ^[0-9]+(,[0-9]+)*$ ]] || { echo "grown_models.sh: --sizes is a list of tool counts like 12,24,48, not '$sizes'" >&2; exit 2; }
[[ "$seeds" =~ ^[1-9][0-9]*$ ]] || { echo "grown_models.sh: --seeds takes a whole number, not '$seeds'" >&2; exit 2; }
cd "$ROOT"
if [[ "$quick" == 1 ]]; then
  out="${out:-runs/grown_quick}"; sizes=12; run_size=(--quick --splits loo)
else
  out="${out:-results/generalisation}"; run_size=(--seeds "$seeds" --splits "$splits")
fi
bash scripts/setup.sh
[[ -f data/dataset_many_to_many.json ]] || bash scripts/make_dataset.sh --lexicon data/lexicon_many_to_many.json \
    --output data/dataset_many_to_many.json --figure ""
PY="$ROOT/.venv/bin/python"
for n in ${sizes//,/ }; do
  echo "== $model_list on the many-to-many lexicon grown to $n tools -> $out/models/many_to_many_$n"
  nice -n 10 "$PY" -m grounding_lab.compose --data data/dataset_many_to_many.json --grow "$n" --models "$model_list" \
      "${run_size[@]}" "${extra[@]}" --out "$out/models/many_to_many_$n" 2>&1 | sed -u "s/^/[$n tools] /"
done
"$PY" -m grounding_lab.lexicon_report "$out"
echo "== wrote $out/report.md"

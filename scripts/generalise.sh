#!/usr/bin/env bash
# Issue 10, beyond the paper's lexicon, into results/generalisation/ (report.md, JSON, growth.png):
# held-out commands on the paper's lexicon and on the many-to-many lexicon (leave-one-out, two
# tools' abstract commands, basic pairs where the lexicon allows them), accuracy and
# language/vision ablations there, words learned later (stage IV with/without rehearsal, from
# scratch), cost against lexicon size (12, 24, 48 tools), and the shipped many-to-many model
# (models/many_to_many.pt + .npz: the many-to-many full run); first, every model family of
# grounding_lab.models on held-out commands (grounding_lab.compose: docs/models.md), whose figure
# and goals open the report. Trainings run under nice 10, as Ray tasks (grounding_lab.sweep).
#
#   scripts/generalise.sh                  # 25 seeds; held-out folds up to 600 epochs per stage,
#                                          # the many-to-many full run up to 1,500 (the budget the shared
#                                          # machine allowed; the paper lexicon's full run: the preset's 10,000)
#   scripts/generalise.sh --quick          # CI size: 3 seeds, 300 epochs, into runs/generalise_quick
#   scripts/generalise.sh --out DIR        # write somewhere else
#   scripts/generalise.sh --report-only    # rewrite DIR/report.md from the JSON already there
#   scripts/generalise.sh --fold-epochs N  # full run: the held-out folds' cap per stage (600; 0: the preset's)
#   scripts/generalise.sh --m2m-full-epochs N  # the many-to-many full run's cap (default 1500; 0: the preset's)
#   scripts/generalise.sh --models-only    # only the model families (then the report)
#   scripts/generalise.sh --models LIST    # which families (default jordan,transfer,transfer:hidden=40,mtrnn,jordan_matched)
#   scripts/generalise.sh --seeds N        # the model families' seeds (default 25)
#   scripts/generalise.sh --model-fold-epochs N  # their held-out folds' stage III cap (default 3000)
#   scripts/generalise.sh --address ADDR   # the model families' tasks on a running Ray cluster (docs/sweeps.md)
#   scripts/generalise.sh --workers N      # their local Ray's workers (default: one per core)
set -euo pipefail
usage() { sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; }
quick=0; out=""; report_only=0; fold_cap=600; m2m_cap=1500; models_only=0
model_list=jordan,transfer,transfer:hidden=40,mtrnn,jordan_matched; model_seeds=25; model_fold_cap=3000; ray_args=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --quick) quick=1 ;;
    --out) out="$2"; shift ;;
    --report-only) report_only=1 ;;
    --fold-epochs) fold_cap="${2:-}"; shift ;;
    --m2m-full-epochs) m2m_cap="${2:-}"; shift ;;
    --models-only) models_only=1 ;;
    --models) model_list="${2:-}"; shift ;;
    --seeds) model_seeds="${2:-}"; shift ;;
    --model-fold-epochs) model_fold_cap="${2:-}"; shift ;;
    --address|--workers)
      [[ $# -ge 2 ]] || { echo "generalise.sh: $1 needs a value" >&2; exit 2; }
      ray_args+=("$1" "$2"); shift ;;
    *) echo "generalise.sh: unknown argument $1 (use --quick, --out DIR, --report-only, --fold-epochs N," \
         "--m2m-full-epochs N, --models-only, --models LIST, --seeds N, --address ADDR, --workers N, --help)" >&2; exit 2 ;;
  esac
  shift
done
for cap in "$fold_cap" "$m2m_cap" "$model_fold_cap"; do
  [[ "$cap" =~ ^[0-9]+$ ]] || { echo "generalise.sh: an epoch cap is a whole number, not '$cap'" >&2; exit 2; }
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
if [[ "$quick" == 1 ]]; then
  out="${out:-runs/generalise_quick}"; size=(--quick); growth_sizes=12,24
else
  out="${out:-results/generalisation}"; size=(); growth_sizes=12,24,48
fi
PY="$ROOT/.venv/bin/python"
[[ "$model_seeds" =~ ^[0-9]+$ ]] || { echo "generalise.sh: --seeds takes a whole number, not '$model_seeds'" >&2; exit 2; }
if [[ "$report_only" == 0 ]]; then
  bash scripts/setup.sh
  [[ -f data/dataset_v1.json ]] || bash scripts/make_dataset.sh
  [[ -f data/dataset_many_to_many.json ]] || bash scripts/make_dataset.sh --lexicon data/lexicon_many_to_many.json \
      --output data/dataset_many_to_many.json --figure ""
  mkdir -p "$out"
  echo "== every model family ($model_list) on held-out commands: many-to-many lexicon, then the paper's"
  echo "   (--quick: the many-to-many lexicon, leave-one-out, 3 seeds x 300 epochs; nice 10), a Ray task each"
  lexicons=(many_to_many:data/dataset_many_to_many.json paper:data/dataset_v1.json)
  if [[ "$quick" == 1 ]]; then msize=(--quick --splits loo); lexicons=("${lexicons[0]}")
  else msize=(--seeds "$model_seeds" --fold-epochs "$model_fold_cap"); fi
  for lex in "${lexicons[@]}"; do
    nice -n 10 "$PY" -m grounding_lab.compose --data "${lex#*:}" --out "$out/models/${lex%%:*}" \
        --models "$model_list" "${msize[@]}" "${ray_args[@]}" 2>&1 | sed -u "s/^/[models ${lex%%:*}] /"
  done
fi
if [[ "$report_only" == 0 && "$models_only" == 0 ]]; then
  echo "== held-out commands, paper | many-to-many lexicon (full run + leave-one-out, then the other splits from"
  echo "   the saved full run), words learned later (stage IV; from scratch = the paper lexicon's full run), cost"
  echo "   against lexicon size ($growth_sizes tools): Ray tasks (grounding_lab.sweep generalise), nice 10"
  nice -n 10 "$PY" -m grounding_lab.sweep generalise --out "$out" "${size[@]}" --fold-epochs "$fold_cap" \
      --m2m-full-epochs "$m2m_cap" --growth-sizes "$growth_sizes" "${ray_args[@]}"
  if [[ "$quick" == 0 ]]; then
    cp "$out/many_to_many/runs/full/best.pt" models/many_to_many.pt
    "$PY" -m grounding_lab.checkpoint export models/many_to_many.pt
  fi
fi
"$PY" -m grounding_lab.lexicon_report "$out"
echo "== wrote $out/report.md"

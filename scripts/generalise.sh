#!/usr/bin/env bash
# Issue 10, beyond the paper's lexicon, into results/generalisation/ (report.md, JSON, growth.png):
# held-out commands on the paper's lexicon and on the many-to-many lexicon (leave-one-out, two
# tools' abstract commands, basic pairs where the lexicon allows them), accuracy and
# language/vision ablations there, words learned later (stage IV with/without rehearsal, from
# scratch), cost against lexicon size (12, 24, 48 tools), and the shipped many-to-many model
# (models/many_to_many.pt + .npz: the many-to-many full run); first, every model family of
# grounding_lab.models on held-out commands (grounding_lab.compose: docs/models.md), whose figure
# and goals open the report. Trainings run under nice 10.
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
#   scripts/generalise.sh --models LIST    # which families (default jordan,transfer,mtrnn,jordan_matched)
#   scripts/generalise.sh --seeds N        # the model families' seeds (default 25)
#   scripts/generalise.sh --model-fold-epochs N  # their held-out folds' stage III cap (default 3000)
set -euo pipefail
usage() { sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; }
quick=0; out=""; report_only=0; fold_cap=600; m2m_cap=1500; models_only=0
model_list=jordan,transfer,mtrnn,jordan_matched; model_seeds=25; model_fold_cap=3000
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
    *) echo "generalise.sh: unknown argument $1 (use --quick, --out DIR, --report-only, --fold-epochs N," \
         "--m2m-full-epochs N, --models-only, --models LIST, --seeds N, --help)" >&2; exit 2 ;;
  esac
  shift
done
for cap in "$fold_cap" "$m2m_cap" "$model_fold_cap"; do
  [[ "$cap" =~ ^[0-9]+$ ]] || { echo "generalise.sh: an epoch cap is a whole number, not '$cap'" >&2; exit 2; }
done
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
if [[ "$quick" == 1 ]]; then
  out="${out:-runs/generalise_quick}"; size=(--quick); growth_sizes=12,24; fold_epochs=(); m2m_full=()
else
  out="${out:-results/generalisation}"; size=(); growth_sizes=12,24,48
  fold_epochs=(); [[ "$fold_cap" == 0 ]] || fold_epochs=(--max-epochs "$fold_cap")
  m2m_full=(); [[ "$m2m_cap" == 0 ]] || m2m_full=(--full-max-epochs "$m2m_cap")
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
  echo "   (--quick: the many-to-many lexicon, leave-one-out, 3 seeds x 300 epochs; nice 10)"
  lexicons=(many_to_many:data/dataset_many_to_many.json paper:data/dataset_v1.json)
  if [[ "$quick" == 1 ]]; then msize=(--quick --splits loo); lexicons=("${lexicons[0]}")
  else msize=(--seeds "$model_seeds" --fold-epochs "$model_fold_cap"); fi
  for lex in "${lexicons[@]}"; do
    nice -n 10 "$PY" -m grounding_lab.compose --data "${lex#*:}" --out "$out/models/${lex%%:*}" \
        --models "$model_list" "${msize[@]}" 2>&1 | sed -u "s/^/[models ${lex%%:*}] /"
  done
fi
if [[ "$report_only" == 0 && "$models_only" == 0 ]]; then
  echo "== held-out commands, paper lexicon | many-to-many lexicon (full run + leave-one-out, then the other"
  echo "   splits from the saved full run in a process of their own; nice 10)"
  split_rest() {  # $1 data, $2 out dir, rest: options; the full run must be saved already
    local data="$1" dir="$2"; shift 2
    nice -n 10 "$PY" -m grounding_lab.generalisation --data "$data" --out "$dir" --reuse \
        --splits tool_pairs,basic_pairs "$@"
  }
  { nice -n 10 "$PY" -m grounding_lab.generalisation --data data/dataset_v1.json --out "$out/paper" --splits loo \
      "${size[@]}" "${fold_epochs[@]}" & split_pid=$!
    while [[ ! -f "$out/paper/runs/full/metrics.json" ]] && kill -0 "$split_pid" 2>/dev/null; do sleep 5; done
    split_rest data/dataset_v1.json "$out/paper" "${size[@]}" "${fold_epochs[@]}"; wait "$split_pid"; } \
      2>&1 | sed -u 's/^/[paper] /' &
  paper_pid=$!
  { nice -n 10 "$PY" -m grounding_lab.generalisation --data data/dataset_many_to_many.json --out "$out/many_to_many" \
      --splits loo "${size[@]}" "${fold_epochs[@]}" "${m2m_full[@]}" & split_pid=$!
    while [[ ! -f "$out/many_to_many/runs/full/metrics.json" ]] && kill -0 "$split_pid" 2>/dev/null; do sleep 5; done
    split_rest data/dataset_many_to_many.json "$out/many_to_many" "${size[@]}" "${fold_epochs[@]}" "${m2m_full[@]}"
    wait "$split_pid"; } 2>&1 | sed -u 's/^/[many-to-many] /' &
  m2m_pid=$!
  wait "$paper_pid"
  echo "== words learned later (stage IV); from scratch = the paper lexicon's full run"
  nice -n 10 "$PY" -m grounding_lab.stage4 --data data/dataset_v1.json --out "$out/stage4" "${size[@]}" \
      --scratch "$out/paper/runs/full/checkpoint.pt"
  wait "$m2m_pid"
  echo "== cost against lexicon size ($growth_sizes tools)"
  nice -n 10 "$PY" -m grounding_lab.growth --out "$out/growth" --sizes "$growth_sizes" "${size[@]}"
  if [[ "$quick" == 0 ]]; then
    cp "$out/many_to_many/runs/full/best.pt" models/many_to_many.pt
    "$PY" -m grounding_lab.checkpoint export models/many_to_many.pt
  fi
fi
"$PY" -m grounding_lab.lexicon_report "$out"
echo "== wrote $out/report.md"

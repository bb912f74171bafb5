#!/usr/bin/env bash
# Reproduce every network result in results/: setup, dataset (only if data/dataset_v1.json is
# missing), then grounding_lab.evidence (the default preset with both stage I versions and the
# paper preset, 25 seeds each, each with its three null models; the paper preset's
# learning-rate x momentum grid; per-seed figures and paired tests), the per-preset
# evaluations (figures, reports) and results/report.md with the claims table.
#
#   scripts/reproduce.sh                 # full: 25 seeds, up to 10,000 epochs per stage (<= 20 min)
#   scripts/reproduce.sh --quick         # CI: 3 seeds, 300 epochs, 2 grid points, into runs/quick
#   scripts/reproduce.sh --out DIR       # write the results somewhere else
set -euo pipefail

usage() { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; }
quick=0
out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --quick) quick=1 ;;
    --out) out="$2"; shift ;;
    *) echo "reproduce.sh: unknown argument $1 (use --quick, --out DIR, --help)" >&2; exit 2 ;;
  esac
  shift
done

source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
if [[ "$quick" == 1 ]]; then
  out="${out:-runs/quick}"; evidence_args=(--quick)
else
  out="${out:-results}"; evidence_args=()
fi

bash scripts/setup.sh
[[ -f data/dataset_v1.json ]] || bash scripts/make_dataset.sh

mkdir -p "$out"
echo "== training and measuring every condition (grounding_lab.evidence), one process per part, nice 10"
# The parts are independent: one process each, so every core works; nice 10 so that other
# people's work on the machine comes first.
pids=()
for part in default_paired default_split paper grid; do
  nice -n 10 python -m grounding_lab.evidence --out "$out" --part "$part" "${evidence_args[@]}" 2>&1 \
    | sed -u "s/^/[$part] /" &
  pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid"; done
python -m grounding_lab.evidence --out "$out" --part merge "${evidence_args[@]}"
default_run="$(python -m grounding_lab.evidence --out "$out" --part default-run)"
for preset in default paper; do
  run="$out/runs/$preset"
  [[ "$preset" == default ]] && run="$default_run"
  # each part evaluated its trained run (grounding_evaluate's figures and report) already
  mkdir -p "$out/$preset"
  cp "$run"/report.md "$run"/evaluation.json "$run"/metrics.json "$run"/*.png "$out/$preset/"
done
python -m grounding_lab.summary "$out" default paper
echo "== wrote $out/report.md, $out/metrics.json and $out/evidence.json"

#!/usr/bin/env bash
# Reproduce every network result in results/: setup, then grounding_lab.evidence (the default
# preset with both stage I versions and the paper preset, 25 seeds each, each with its three null
# models, each judged again under two perturbations, the native build and jittered joints; the
# paper preset's learning-rate x momentum grid; per-seed figures and paired tests), the per-preset
# evaluations (figures, reports) and results/report.md with the claims table.
#
#   scripts/reproduce.sh                 # full: 25 seeds, up to 10,000 epochs per stage
#   scripts/reproduce.sh --quick         # CI size: 3 seeds, 300 epochs, 2 grid points, into runs/quick
#   scripts/reproduce.sh --verify        # run everything into a temporary folder, compare with results/
#                                        # (with --quick: with results/quick, what CI checks)
#   scripts/reproduce.sh --out DIR       # write the results somewhere else
#   scripts/reproduce.sh --data FILE     # train on another data set (results/ is made only from the
#                                        # canonical one, data/canonical.sha256, unless --data says so)
#   scripts/reproduce.sh --fast          # the native fused build (faster; its figures differ by CPU)
#   scripts/reproduce.sh --address auto  # run the parts on a running Ray cluster (docs/sweeps.md)
#   scripts/reproduce.sh --workers N     # the local Ray's workers (default: one per core)
set -euo pipefail

usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; }
quick=0
verify=0
out=""
data=""
fast=0
ray_args=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --quick) quick=1 ;;
    --verify) verify=1 ;;
    --fast) fast=1 ;;
    --out|--data)
      [[ $# -ge 2 ]] || { echo "reproduce.sh: $1 needs a value" >&2; exit 2; }
      [[ "$1" == --out ]] && out="$2" || data="$2"; shift ;;
    --address|--workers)
      [[ $# -ge 2 ]] || { echo "reproduce.sh: $1 needs a value" >&2; exit 2; }
      ray_args+=("$1" "$2"); shift ;;
    *) echo "reproduce.sh: unknown argument $1 (use --quick, --verify, --out DIR, --data FILE, --fast, --address ADDR, --workers N, --help)" >&2; exit 2 ;;
  esac
  shift
done
if [[ "$verify" == 1 && -n "$out" ]]; then
  echo "reproduce.sh: --verify writes to a temporary folder and compares it with results/; it takes no --out" >&2; exit 2
fi

source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
if [[ "$quick" == 1 ]]; then
  # --quick writes runs/quick; --quick --verify compares with the committed results/quick
  reference="results/quick"; default_out="runs/quick"; evidence_args=(--quick)
else
  reference="results"; default_out="results"; evidence_args=()
fi
if [[ "$verify" == 1 ]]; then
  out="$(mktemp -d "${TMPDIR:-/tmp}/reproduce-verify.XXXXXX")"
  [[ -f "$reference/evidence.json" ]] \
    || { echo "reproduce.sh: $reference/evidence.json does not exist: nothing to verify (run without --verify first)" >&2; exit 2; }
fi
out="${out:-$default_out}"
[[ "$fast" == 1 ]] && export GROUNDING_LAB_BUILD=native
# The libraries' CPU-picked code paths pinned (icub_sim/portable.py), so evaluation and
# statistics give the same numbers on every x86-64 CPU, like the portable build's training.
eval "$(python -m icub_sim.portable)"

bash scripts/setup.sh
if [[ -n "$data" ]]; then
  [[ -f "$data" ]] || { echo "reproduce.sh: data set $data does not exist" >&2; exit 2; }
else
  data="data/dataset_v1.json"
  [[ -f "$data" ]] || bash scripts/make_dataset.sh
  # results/ comes from the canonical data set only: say so in one line rather than write figures
  # that nobody can reproduce.
  python -m grounding_lab.provenance check "$data" \
    || { echo "reproduce.sh: refusing to write $out from it; name a data set with --data to train on it anyway" >&2; exit 2; }
fi
evidence_args+=(--data "$data")

mkdir -p "$out"
echo "== training and measuring every condition (grounding_lab.evidence) into $out: Ray tasks, nice 10"
echo "   $(python -m grounding_lab.provenance show "$data" | python -c 'import json,sys; from grounding_lab.provenance import label; print(label(json.load(sys.stdin)))')"
# Each part (a preset, a preset under a perturbation, the grid) is one Ray task (grounding_lab.sweep):
# one worker per core, or a cluster's with --address; parts finished before are skipped.
nice -n 10 python -m grounding_lab.evidence --out "$out" --part all "${evidence_args[@]}" "${ray_args[@]}"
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
if [[ "$verify" == 1 ]]; then
  exec python -m grounding_lab.verify "$reference" "$out"
fi

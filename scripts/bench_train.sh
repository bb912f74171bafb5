#!/usr/bin/env bash
# Training speed, one JSON line: the hand-written BPTT, autograd, torch.func, torch.compile and the
# fused C++ trainer on the same batch in one run (gradient ms), seed-epochs/s of 25 seeds x 3 stages
# for the fused, torch-BPTT and plain-autograd trainers with their ratios, the fused rate at 25, 100
# and 300 networks per batch, the portable (default) and native fused builds side by side ("builds"),
# and the 25 x 3 x 10,000 worst case (--worst-case runs it in full).
#   scripts/bench_train.sh [--epochs N] [--baseline-epochs N] [--no-compile] [--worst-case] [--threads N]
# Runs under nice, so interactive work keeps its cores; see python -m grounding_lab.bench --help.
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0
fi
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
exec nice -n 10 python -m grounding_lab.bench "$@"

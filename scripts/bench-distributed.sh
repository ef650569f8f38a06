#!/usr/bin/env bash
# Data-parallel training throughput on this machine: `anyrig train tokenizer` with the small
# config (global batch 16 over 4 rigs) on the example rigs, as 1 process and as 2 processes
# (`anyrig launch --nproc 2`), one LibTorch thread each; steps/s, windows/s and the
# all-reduce time per step (gradients, codebook statistics, the schedule broadcast), written
# to results/distributed.md.
#   bash scripts/bench-distributed.sh [STEPS (default 60)]
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:-60}"
source scripts/lib.sh
A="$(anyrig_program)"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$TMP/data"
cp examples/rigs/*.bvh "$TMP/data/"
run() {  # out nproc [threads]
  local cmd=(train tokenizer --config configs/tokenizer/small.yaml --data "$TMP/data" --out "$TMP/$1"
             --steps "$STEPS" --threads "${3:-1}" --seed 1 --quiet --cache "$TMP/warm/corpus.h5")
  local start end
  start=$(date +%s.%N)
  if [ "$2" = 1 ]; then "$A" "${cmd[@]}"; else "$A" launch --nproc "$2" -- "$A" "${cmd[@]}"; fi
  end=$(date +%s.%N)
  echo "$start $end" > "$TMP/$1.time"
}
# warm the corpus cache once, so both runs start in the same state
"$A" train tokenizer --config configs/tokenizer/small.yaml --data "$TMP/data" --out "$TMP/warm" \
  --steps 1 --threads 1 --quiet
run one 1
run two 2
run one_two_threads 1 2
# the step lines after the first logging interval (start-up excluded)
stat_of() {  # out field(windows|allreduce)
  grep '^step ' "$TMP/$1/train.log" | tail -n +2 | awk -v f="$2" '
    { for (i = 1; i <= NF; i++) {
        if (f == "windows" && $(i + 1) == "windows/s,") { s += $i; n++ }
        if (f == "allreduce" && $i == "all-reduce") { s += $(i + 1); n++ } } }
    END { if (n) printf "%.2f", s / n; else printf "-" }'
}
wall() { awk '{ printf "%.1f", $2 - $1 }' "$TMP/$1.time"; }
{
  echo "# Data-parallel training throughput"
  echo
  echo "Written by \`bash scripts/bench-distributed.sh $STEPS\` on $(date -u +%Y-%m-%d), $(nproc) cores."
  echo "\`anyrig train tokenizer --config configs/tokenizer/small.yaml\` (global batch 16 over 4 rigs) on"
  echo "the example rigs, $STEPS steps, one LibTorch thread per process; rates are the mean of the"
  echo "logged intervals after the first (start-up excluded). 2 processes: \`anyrig launch --nproc 2\`."
  echo
  echo "| processes x threads | windows/s | steps/s | all-reduce ms/step | wall s (incl. start-up) |"
  echo "|---|---|---|---|---|"
  for out in one two one_two_threads; do
    n="1 x 1"; [ "$out" = two ] && n="2 x 1"; [ "$out" = one_two_threads ] && n="1 x 2"
    w=$(stat_of $out windows)
    s=$(awk -v w="$w" 'BEGIN { printf "%.2f", w / 16 }')
    echo "| $n | $w | $s | $(stat_of $out allreduce) | $(wall $out) |"
  done
  echo
  echo "The all-reduce column is the time a rank spends in collectives per step, waiting for the"
  echo "slower rank included (the ranks' per-rig sub-batches differ in joints and frames;"
  echo "\`BalanceSlots\` in train/sampler.h hands them out largest first to the less loaded rank)."
} > results/distributed.md
cat results/distributed.md

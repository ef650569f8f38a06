#!/usr/bin/env bash
# The pre-training experiment (the paper's Table: pre-training on new species), written to
# results/finetune.md. The clips of the four zero-shot species (wolf, stag, velociraptor,
# spider; never seen by the shipped tokenizer) are split per species into tune clips and
# held-out clips (every third clip, in file order). The tokenizer is tuned with 10 %, 30 %
# and 100 % of each species' tune clips (at least one), once from the shipped model and once
# from scratch (fresh weights, the same config and statistics), on the same step budget, and
# scored on the held-out clips (JR rad, JP and JPL % of height). Last, the 100 % tuned model
# is scored on Bandai test clips beside the shipped one: does tuning break the old species?
#   bash scripts/finetune-experiment.sh [STEPS (default 300)] [PARALLEL RUNS (default 2)]
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:-300}"
PARALLEL="${2:-2}"
source scripts/lib.sh
A="$(anyrig_program)"
DATA="$(cd ../shared/data && pwd)"
BASE=models/tokenizer.h5
WORK="${FINETUNE_WORK:-/tmp/anyrig-finetune}"
mkdir -p "$WORK/manifests"
OUT=results/finetune.md

# Per species: every third clip held out, the rest tune clips; then the fraction manifests
# (absolute file paths; tune clips as split "train", held-out clips as split "test").
grep '"split": "zeroshot"' "$DATA/manifest.jsonl" | sort > "$WORK/zeroshot.jsonl"
for pct in 10 30 100; do
  : > "$WORK/manifests/f$pct.jsonl"
done
for species in wolf stag velociraptor spider; do
  grep "\"species\": \"$species\"" "$WORK/zeroshot.jsonl" > "$WORK/$species.jsonl" || true
  awk 'NR % 3 == 0' "$WORK/$species.jsonl" > "$WORK/$species.heldout"
  awk 'NR % 3 != 0' "$WORK/$species.jsonl" > "$WORK/$species.tune"
  n=$(wc -l < "$WORK/$species.tune")
  for pct in 10 30 100; do
    take=$(( (n * pct + 99) / 100 ))
    [ "$take" -ge 1 ] || take=1
    head -n "$take" "$WORK/$species.tune" | sed 's/"split": "zeroshot"/"split": "train"/' >> "$WORK/manifests/f$pct.jsonl"
    sed 's/"split": "zeroshot"/"split": "test"/' "$WORK/$species.heldout" >> "$WORK/manifests/f$pct.jsonl"
  done
done
for pct in 10 30 100; do
  sed -i "s|\"file\": \"|\"file\": \"$DATA/|" "$WORK/manifests/f$pct.jsonl"
done

run() {  # init pct
  local init=$1 pct=$2 extra=()
  [ "$init" = scratch ] && extra=(--from-scratch)
  [ "$init" = frozen ] && extra=(--freeze encoder,codebooks)
  if [ "${REUSE:-0}" = 1 ] && grep -q "^done: step $STEPS," "$WORK/${init}_$pct/train.log" 2>/dev/null; then
    return 0
  fi
  rm -rf "$WORK/${init}_$pct"
  "$A" finetune tokenizer --data "$WORK/manifests/f$pct.jsonl" --from "$BASE" \
    --out "$WORK/${init}_$pct" --steps "$STEPS" --seed 1 --threads 1 --lr 2e-4 --quiet \
    "${extra[@]}" > /dev/null 2>&1 || { echo "run ${init}_$pct failed: see $WORK/${init}_$pct/train.log" >&2; return 1; }
}
jobs_running() { jobs -rp | wc -l; }
start=$(date +%s)
for job in pretrained:100 scratch:100 pretrained:30 scratch:30 pretrained:10 scratch:10 frozen:100; do
  init=${job%:*}
  pct=${job#*:}
  {
    run "$init" "$pct" &
    while [ "$(jobs_running)" -ge "$PARALLEL" ]; do sleep 2; done
  }
done
wait
GSTEPS="${GENERATOR_STEPS:-300}"
if ! { [ "${REUSE:-0}" = 1 ] && grep -q "^done: step $GSTEPS," "$WORK/generator_100/train.log" 2>/dev/null; }; then
  rm -rf "$WORK/generator_100"
  "$A" finetune generator --data "$WORK/manifests/f100.jsonl" --out "$WORK/generator_100" \
    --steps "$GSTEPS" --seed 1 --threads 2 --quiet > /dev/null 2>&1 ||
    { echo "generator run failed: see $WORK/generator_100/train.log" >&2; exit 1; }
fi
minutes=$(( ($(date +%s) - start) / 60 ))
"$A" eval generator --seeds 8 --threads 2 -o "$WORK/probes_before.md" > /dev/null 2>&1
"$A" eval generator --seeds 8 --threads 2 --model "$WORK/generator_100/model.h5" \
  -o "$WORK/probes_after.md" > /dev/null 2>&1

# Held-out scores from each run's summary ("after:" line; the "before:" line is the shipped
# model, zero-shot).
score() {  # log which(before|after) field(JR|JP|JPL)
  grep "^$2:" "$1" | tail -1 | sed -E "s/.* $3 ([0-9.e+-]+).*/\1/"
}
clips() {  # usable tune clips (the run's log; the manifest lists some too short to use)
  grep -o '[0-9]* training clips' "$WORK/pretrained_$1/train.log" | tail -1 | cut -d' ' -f1
}
held=$(grep -c '"split": "test"' "$WORK/manifests/f100.jsonl")
"$A" eval tokenizer --split test --source bandai-ds2 --max-clips 24 --model "$BASE" \
  --threads 2 -o "$WORK/bandai_before.md" > /dev/null 2>&1
"$A" eval tokenizer --split test --source bandai-ds2 --max-clips 24 \
  --model "$WORK/pretrained_100/model.h5" --threads 2 -o "$WORK/bandai_after.md" > /dev/null 2>&1
"$A" eval tokenizer --split test --source bandai-ds2 --max-clips 24 \
  --model "$WORK/frozen_100/model.h5" --threads 2 -o "$WORK/bandai_frozen.md" > /dev/null 2>&1
bandai() {  # file column-name -> the first table row's value of that column
  awk -F'|' -v want="$2" '
    /^\|/ && !header { for (i = 1; i <= NF; i++) { gsub(/^ +| +$/, "", $i); if ($i == want) col = i }; header = 1; next }
    /^\|[-| ]+\|$/ { next }
    /^\|/ && header && col { v = $col; gsub(/^ +| +$/, "", v); print v; exit }' "$1"
}

{
  echo "# Fine-tuning on new species: the pre-training experiment"
  echo
  echo "Written by \`bash scripts/finetune-experiment.sh $STEPS $PARALLEL\` on $(date -u +%Y-%m-%d)"
  echo "($minutes min for the runs this invocation made, $PARALLEL at a time on one LibTorch thread each)."
  echo
  echo "- Species: wolf, stag, velociraptor, spider (the zero-shot split; the shipped tokenizer"
  echo "  never saw them). Per species every third clip is held out: $held held-out clips"
  echo "  ($(grep -o '[0-9]* validation clips' "$WORK/pretrained_100/train.log" | tail -1 | cut -d' ' -f1) long enough to use)."
  echo "- Each run: \`anyrig finetune tokenizer --data MANIFEST --steps $STEPS --lr 2e-4 --seed 1\`,"
  echo "  batch 16 (the model's own config), normalisation statistics of the shipped model."
  echo "  *Pre-trained* starts from \`$BASE\`, *scratch* from fresh weights (\`--from-scratch\`)."
  echo "- Scores on the held-out clips (tokenize and decode onto the clip's own rig): JR in rad,"
  echo "  JP (world path) and JPL (facing frame) in % of the rig height."
  echo
  echo "| tune data | clips | scratch JR | scratch JP | scratch JPL | pre-trained JR | pre-trained JP | pre-trained JPL |"
  echo "|---|---|---|---|---|---|---|---|"
  for pct in 10 30 100; do
    s="$WORK/scratch_$pct/train.log"
    p="$WORK/pretrained_$pct/train.log"
    echo "| $pct % | $(clips $pct) | $(score "$s" after JR) | $(score "$s" after JP) | $(score "$s" after JPL) | $(score "$p" after JR) | $(score "$p" after JP) | $(score "$p" after JPL) |"
  done
  p="$WORK/pretrained_100/train.log"
  echo "| 0 (shipped model, zero-shot) | 0 | | | | $(score "$p" before JR) | $(score "$p" before JP) | $(score "$p" before JPL) |"
  f="$WORK/frozen_100/train.log"
  echo "| 100 %, encoder and codebooks frozen | $(clips 100) | | | | $(score "$f" after JR) | $(score "$f" after JP) | $(score "$f" after JPL) |"
  echo
  echo "The paper (SATA, pre-training table, JP): 10 % of the data 14.34 from scratch, 7.71"
  echo "pre-trained; with all data the gap closes."
  echo
  echo "## The old species after tuning (Bandai test, 24 clips)"
  echo
  echo "| model | JR | JP %h | JPL %h | JPL cm |"
  echo "|---|---|---|---|---|"
  for which in before after frozen; do
    f="$WORK/bandai_$which.md"
    label="shipped model"
    [ "$which" = after ] && label="tuned on 100 % of the new species"
    [ "$which" = frozen ] && label="the same, encoder and codebooks frozen"
    echo "| $label | $(bandai "$f" 'JR (rad)') | $(bandai "$f" 'JP (%h)') | $(bandai "$f" 'JPL (%h)') | $(bandai "$f" 'JPL (cm)') |"
  done
  echo
  echo "## The generator tuned on the same clips with their captions"
  echo
  echo "\`anyrig finetune generator --data MANIFEST --steps $GSTEPS --seed 1\` (lr 1e-4, batch 64, the"
  echo "shipped tokenizer's tokens), held-out cross-entropies from its summary:"
  echo
  echo '```'
  grep -E "^(held-out|before|after)" "$WORK/generator_100/train.log" | tail -3
  echo '```'
  echo
  echo "Kinematic probes (\`anyrig eval generator --seeds 8\`), shipped generator, then tuned:"
  echo
  for which in before after; do
    echo "| prompt | rig | measure | value | check | passes |"
    echo "|---|---|---|---|---|---|"
    grep '^| a ' "$WORK/probes_$which.md"
    echo
  done
} > "$OUT"
cat "$OUT"

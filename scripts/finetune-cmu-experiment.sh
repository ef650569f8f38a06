#!/usr/bin/env bash
# What would bring the CMU rig (the cross split: a human rig of another joint set, never
# trained on) to the target of 5 cm JPL? This measures the answer "a few clips of that rig":
# the shipped tokenizer is fine-tuned on three of the five CMU clips and scored on the two
# walks it did not see, beside the shipped model on the same two. Written to
# results/finetune_cmu.md. The shipped model itself never trains on the cross split.
#   bash scripts/finetune-cmu-experiment.sh [STEPS (default 300)] [THREADS (default 2)]
#   (REUSE=1 keeps a finished run of the same STEPS in $FINETUNE_WORK and only scores it)
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:-300}"
THREADS="${2:-2}"
source scripts/lib.sh
A="$(anyrig_program)"
DATA="$(cd ../shared/data && pwd)"
BASE=models/tokenizer.h5
WORK="${FINETUNE_WORK:-/tmp/anyrig-finetune-cmu}"
OUT=results/finetune_cmu.md
mkdir -p "$WORK"
M="$WORK/cmu.jsonl"
: > "$M"
while read -r line; do
  case "$line" in
    *cmu/02_01.bvh*|*cmu/131_01.bvh*) split=test ;;
    *) split=train ;;
  esac
  echo "$line" | sed -e "s/\"split\": \"cross\"/\"split\": \"$split\"/" \
    -e "s|\"file\": \"|\"file\": \"$DATA/|" >> "$M"
done < <(grep '"split": "cross"' "$DATA/manifest.jsonl" | grep '"skeleton": "cmu"')
[ "$(grep -c '"split": "test"' "$M")" -eq 2 ] || { echo "finetune-cmu: the two held-out walks are not in the manifest" >&2; exit 1; }

start=$(date +%s)
if ! { [ "${REUSE:-0}" = 1 ] && grep -q "^done: step $STEPS," "$WORK/tuned/train.log" 2>/dev/null; }; then
  rm -rf "$WORK/tuned"
  "$A" finetune tokenizer --data "$M" --from "$BASE" --out "$WORK/tuned" --steps "$STEPS" \
    --seed 1 --threads "$THREADS" --lr 2e-4 --quiet > /dev/null 2>&1 ||
    { echo "finetune-cmu: the run failed: see $WORK/tuned/train.log" >&2; exit 1; }
  echo $(( ($(date +%s) - start) / 60 )) > "$WORK/tuned/minutes"
fi
"$A" eval tokenizer --manifest "$M" --split test --model "$BASE" --threads "$THREADS" \
  -o "$WORK/before.md" > /dev/null 2> "$WORK/eval.err" ||
  { cat "$WORK/eval.err" >&2; exit 1; }
"$A" eval tokenizer --manifest "$M" --split test --model "$WORK/tuned/model.h5" \
  --threads "$THREADS" -o "$WORK/after.md" > /dev/null 2> "$WORK/eval.err" ||
  { cat "$WORK/eval.err" >&2; exit 1; }

row() {  # report -> the "all" row of its first table (reconstruction)
  grep -m1 '^| \*\*all\*\*' "$1" | sed 's/^| \*\*all\*\* |//'
}
rest() {  # report -> the "all" row of its second table (rest-pose baseline)
  grep '^| \*\*all\*\*' "$1" | sed -n 2p | sed 's/^| \*\*all\*\* |//'
}
{
  echo "# Fine-tuning the tokenizer on the CMU rig"
  echo
  echo "Written by \`bash scripts/finetune-cmu-experiment.sh $STEPS $THREADS\` on $(date -u +%Y-%m-%d)"
  echo "(the run: $(cat "$WORK/tuned/minutes" 2>/dev/null || echo '?') min on $(grep -o 'threads [0-9]*' "$WORK/tuned/train.log" | head -1 | tr -d '\n'))."
  echo
  echo "- Tune clips: cmu/05_06, 131_02, 131_03 (dance, two hops); held out: cmu/02_01 and"
  echo "  131_01 (walks). The cross split is never in the shipped model's training."
  echo "- Run: \`anyrig finetune tokenizer --data MANIFEST --from $BASE --steps $STEPS --lr 2e-4 --seed 1\`."
  echo "- Scores: \`anyrig eval tokenizer --manifest MANIFEST --split test\` on the two held-out walks."
  echo
  echo "| model | clips | JR (rad) | RT (%h) | JP (%h) | JP (cm) | JPL (%h) | JPL (cm) | FS (%h/s) | GP (%h) |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  echo "| shipped | $(row "$WORK/before.md")"
  echo "| tuned $STEPS steps on 3 CMU clips | $(row "$WORK/after.md")"
  echo "| rest pose | $(rest "$WORK/before.md")"
} > "$OUT.tmp"
mv "$OUT.tmp" "$OUT"
echo "finetune-cmu: wrote $OUT"

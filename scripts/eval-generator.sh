#!/usr/bin/env bash
# Writes results/generator.md and results/generator/: `anyrig eval generator` (kinematic
# probes on a human, a fox and the zero-shot wolf over 8 seeds; text -> BVH speed per stage),
# the generated clips of seed 0 as a contact sheet and a video, and the root travel that the
# data path gives in-place creature loops (source loop | with root travel | generated).
# With METRICS=1 it also trains the text-motion evaluator and scores the test split (its
# captions, then the hand-written paraphrases of bench/plain_language/paraphrased_test.jsonl)
# (R-precision, FID, MM-Dist, diversity, multimodality; about 10 minutes on 2 cores).
#   [METRICS=1] bash scripts/eval-generator.sh [GENERATOR] [TOKENIZER]   (ANYRIG_BUILD_DIR: the build folder, default build)
set -euo pipefail
cd "$(dirname "$0")/.."
GEN="${1:-models/generator.h5}"
TOK="${2:-models/tokenizer.h5}"
source scripts/lib.sh
A="$(anyrig_program)"
DATA=../shared/data
OUT=results/generator
mkdir -p "$OUT"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
EXTRA=()
if [ "${METRICS:-0}" = 1 ]; then EXTRA=(--metrics --repeats 3 --paraphrases bench/plain_language/paraphrased_test.jsonl); fi
"$A" eval generator --model "$GEN" --tokenizer "$TOK" --seeds 8 --out-dir "$OUT" -o "$TMP/probes.md" "${EXTRA[@]}" > /dev/null
"$A" render "$OUT"/human_walks.bvh "$OUT"/human_runs.bvh "$OUT"/human_stands.bvh \
  "$OUT"/human_jumps.bvh "$OUT"/human_raises_right_hand.bvh "$OUT"/human_strolls.bvh \
  -o "$OUT/human_probes.png" --title "generated on the Bandai rig (seed 0)" \
  --label "walks forward" --label "runs forward" --label "stands still" --label "jumps up" \
  --label "raises the right hand" --label "strolls"
"$A" render "$OUT"/fox_gallops.bvh "$OUT"/fox_idle.bvh "$OUT"/wolf_gallops.bvh "$OUT"/wolf_idle.bvh \
  -o "$OUT/quadruped_probes.png" --title "generated on the fox and the never-trained wolf (seed 0)" \
  --label "a fox gallops" --label "a fox stands idle" --label "a wolf gallops (zero-shot)" \
  --label "a wolf stands idle (zero-shot)"
"$A" render "$OUT"/human_walks.bvh "$OUT"/human_jumps.bvh "$OUT"/fox_gallops.bvh "$OUT"/wolf_gallops.bvh \
  -o "$OUT/probes.mp4" --label "a person walks forward" --label "a person jumps up" \
  --label "a fox gallops" --label "a wolf gallops (zero-shot)" --title "anyrig generate"
# Root travel: the in-place Quaternius loop, the same loop as the training data sees it, and
# a generated gallop.
"$A" bvh convert "$DATA/quaternius/Fox__Gallop.bvh" -o "$TMP/fox_gallop_travel.bvh" --root-travel 2> "$TMP/travel.txt"
"$A" render "$DATA/quaternius/Fox__Gallop.bvh" "$TMP/fox_gallop_travel.bvh" "$OUT"/fox_gallops.bvh \
  -o "$OUT/root_travel.png" --title "root travel: in-place loop | with root travel (training data) | generated" \
  --label "Fox__Gallop.bvh (in place)" --label "with root travel" --label "generated: a fox gallops"
{
  echo "# Generator: kinematic probes and speed"
  echo
  echo "Written by \`bash scripts/eval-generator.sh $GEN $TOK\` on $(date -u +%Y-%m-%d)."
  echo "Generator: $("$A" model info "$GEN" | grep -E '^(config|parameters|tokenizer_hash):' | tr '\n' ' ')"
  echo
  cat "$TMP/probes.md"
  echo
  echo "Root travel (\`$(cat "$TMP/travel.txt" | head -1)\`)."
  echo
  echo "Pictures: \`results/generator/human_probes.png\`, \`quadruped_probes.png\`, \`probes.mp4\`,"
  echo "\`root_travel.png\`; the seed-0 clips are the \`.bvh\` files beside them."
} > results/generator.md
echo "wrote results/generator.md"

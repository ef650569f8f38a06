#!/usr/bin/env bash
# Pictures of the tokenizer for results/: a contact sheet and a video of a source clip, its
# reconstruction through the tokens and retargets across species (human <-> fox, human ->
# spider), made with the shipped model (or MODEL) and `anyrig render`.
#   bash scripts/tokenizer-pictures.sh [MODEL]      (ANYRIG_BUILD_DIR: the build folder, default build)
set -euo pipefail
cd "$(dirname "$0")/.."
MODEL="${1:-models/tokenizer.h5}"
source scripts/lib.sh
A="$(anyrig_program)"
OUT=results/tokenizer
mkdir -p "$OUT"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
H=examples/rigs/human_bandai_walk.bvh
F=examples/rigs/fox_walk.bvh
S=examples/rigs/spider_walk.bvh
"$A" reconstruct "$H" -o "$TMP/human_reconstructed.bvh" --model "$MODEL"
"$A" retarget "$H" --rig "$F" -o "$TMP/human_on_fox.bvh" --model "$MODEL"
"$A" retarget "$H" --rig "$S" -o "$TMP/human_on_spider.bvh" --model "$MODEL"
"$A" reconstruct "$F" -o "$TMP/fox_reconstructed.bvh" --model "$MODEL"
"$A" retarget "$F" --rig "$H" -o "$TMP/fox_on_human.bvh" --model "$MODEL"
"$A" render "$H" "$TMP/human_reconstructed.bvh" "$TMP/human_on_fox.bvh" "$TMP/human_on_spider.bvh" \
  -o "$OUT/human_walk.png" --title "human walk: source | reconstruction | on a fox | on a spider (zero-shot rig)"
"$A" render "$H" "$TMP/human_reconstructed.bvh" "$TMP/human_on_fox.bvh" "$TMP/human_on_spider.bvh" \
  -o "$OUT/human_walk.mp4" --frames 0:120 --label source --label reconstruction --label fox \
  --label spider --title "a human walk through the tokenizer"
"$A" render "$F" "$TMP/fox_reconstructed.bvh" "$TMP/fox_on_human.bvh" \
  -o "$OUT/fox_walk.png" --title "fox walk: source | reconstruction | on a human"
"$A" render "$F" "$TMP/fox_reconstructed.bvh" "$TMP/fox_on_human.bvh" -o "$OUT/fox_walk.mp4" \
  --label source --label reconstruction --label human --title "a fox walk through the tokenizer"
echo "wrote $OUT/{human_walk,fox_walk}.{png,mp4}"

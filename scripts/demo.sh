#!/usr/bin/env bash
# The main job on the shipped models: text -> motion on a human, a quadruped and a species
# never seen in training (the spider), rendered as a contact sheet, a video and a web page
# (out/generated*). Then the tokenizer on its own (tokens, reconstruction, retargeting between
# species) and every example rig through canonical form and motion features and back, with its
# joint descriptions and a sentence embedding. Outputs: out/.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib.sh
A="$(anyrig_program)"
mkdir -p out
# Text to motion with models/generator.h5 and its tokenizer models/tokenizer.h5.
if [ -f models/generator.h5 ] && [ -f models/tokenizer.h5 ]; then
  mkdir -p out/generated
  "$A" generate --prompts examples/prompts.txt --seed 1
  G=out/generated
  "$A" render $G/person_walks.bvh $G/person_runs_cmu.bvh $G/person_jumps_accad.bvh \
    $G/fox_gallops.bvh $G/fox_idle.bvh $G/spider_walks.bvh $G/trex_walks.bvh \
    -o out/generated.png --title "anyrig generate: examples/prompts.txt"
  "$A" render $G/person_walks.bvh $G/fox_gallops.bvh $G/spider_walks.bvh -o out/generated.mp4 \
    --label "a person walks forward" --label "a fox gallops" --label "a spider walks (zero-shot)" \
    --title "anyrig generate"
  "$A" view $G/*.bvh -o out/generated.html
fi
for f in examples/rigs/*.bvh; do
  name=$(basename "$f" .bvh)
  "$A" bvh info "$f"
  "$A" bvh describe "$f" -o "out/${name}_joints.yaml"
  # BVH -> canonical form -> 26-D features -> 14-D output -> BVH (the path the models use).
  "$A" bvh convert "$f" -o "out/${name}_via_features.bvh" --via-features
  echo
done
# Sentence encoder (USE Lite, LibTorch): cosine similarity of two captions.
echo "text similar: $("$A" text similar "a person walks forward" "someone strides ahead")"
# Stick-figure contact sheet of every example rig, and a page that plays them (render/).
"$A" render examples/rigs/*.bvh -o out/example_rigs.png --title "anyrig example rigs"
"$A" render examples/rigs/fox_walk.bvh out/fox_walk_via_features.bvh -o out/fox_round_trip.mp4 \
  --label input --label "via features" --title "a fox walks: input | via features"
"$A" view examples/rigs/*.bvh -o out/example_rigs.html
# The tokenizer: motion -> 6 layers of tokens -> motion, on its own rig and across species.
if [ -f models/tokenizer.h5 ]; then
  H=examples/rigs/human_bandai_walk.bvh F=examples/rigs/fox_walk.bvh S=examples/rigs/spider_walk.bvh
  "$A" tokenize "$H" -o out/human_walk_tokens.h5
  "$A" detokenize out/human_walk_tokens.h5 --rig "$H" -o out/human_walk_from_tokens.bvh
  "$A" reconstruct examples/rigs/human_accad_walk.bvh -o out/accad_walk_reconstructed.bvh
  "$A" retarget "$H" --rig "$F" -o out/human_walk_on_fox.bvh
  "$A" retarget "$F" --rig "$H" -o out/fox_walk_on_human.bvh
  "$A" retarget "$H" --rig "$S" -o out/human_walk_on_spider.bvh
  "$A" render "$H" out/human_walk_from_tokens.bvh out/human_walk_on_fox.bvh \
    out/human_walk_on_spider.bvh -o out/retarget.png --title "a human walk: source | tokens | fox | spider"
  "$A" render "$H" out/human_walk_from_tokens.bvh out/human_walk_on_fox.bvh \
    out/human_walk_on_spider.bvh -o out/retarget.mp4 --label source --label "from tokens" \
    --label fox --label spider --title "a human walk through the tokenizer"
fi
echo "demo: outputs in out/ (open out/example_rigs.html in a browser)"

#!/usr/bin/env bash
# The main job on the shipped examples: what anyrig can do end to end today (until a model
# ships): every example rig through canonical form and motion features and back, its joint
# descriptions, a sentence embedding, and pictures of the result. Outputs go to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
A=build/app/anyrig
mkdir -p out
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
# Stick-figure contact sheet of every example rig, and a page that plays them (app/render).
"$A" render examples/rigs/*.bvh -o out/example_rigs.png --title "anyrig example rigs"
"$A" render examples/rigs/fox_walk.bvh out/fox_walk_via_features.bvh -o out/fox_round_trip.mp4 \
  --label input --label "via features" --title "a fox walks: input | via features"
"$A" view examples/rigs/*.bvh -o out/example_rigs.html
echo "demo: outputs in out/ (open out/example_rigs.html in a browser)"

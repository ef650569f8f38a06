#!/usr/bin/env bash
# The main job on the shipped examples: what anyrig can do end to end today.
set -euo pipefail
cd "$(dirname "$0")/.."
A=build/app/anyrig
mkdir -p out
for f in examples/rigs/*.bvh; do
  "$A" bvh info "$f"
done
# Sentence encoder (USE Lite, LibTorch): cosine similarity of two captions.
echo "text similar: $("$A" text similar "a person walks forward" "someone strides ahead")"
# Stick-figure contact sheet of every example rig, and a page that plays them (app/render).
"$A" render examples/rigs/*.bvh -o out/example_rigs.png --title "anyrig example rigs"
"$A" view examples/rigs/*.bvh -o out/example_rigs.html

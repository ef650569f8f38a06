#!/usr/bin/env bash
# The main job on the shipped examples: what anyrig can do end to end today.
set -euo pipefail
cd "$(dirname "$0")/.."
A=build/app/anyrig
mkdir -p out
for f in examples/rigs/*.bvh; do
  "$A" bvh info "$f"
done

#!/usr/bin/env bash
# Writes results/unseen_rigs.md and results/unseen_rigs/*.png: `anyrig eval rigs` on the
# third-party BVH files of bench/unseen_rigs (never trained on; SOURCES.md says where each
# comes from), each beside its baselines, and a contact sheet per file (the file's own clip,
# its reconstruction, a generated walk). Files whose licence keeps them out of git are
# skipped with their checksum when absent.
#   bash scripts/eval-unseen-rigs.sh [TOKENIZER] [GENERATOR]     (THREADS=T, default 2)
set -euo pipefail
cd "$(dirname "$0")/.."
TOK="${1:-models/tokenizer.h5}"
GEN="${2:-models/generator.h5}"
source scripts/lib.sh
A="$(anyrig_program)"
LIST=bench/unseen_rigs/rigs.tsv
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
# Only the files present (a fresh clone lacks those it may not redistribute).
missing=()
while IFS=$'\t' read -r file rest; do
  case "$file" in ''|'#'*) echo "$file${rest:+	$rest}" >> "$TMP/list.tsv"; continue ;; esac
  if [ -f "bench/unseen_rigs/$file" ]; then
    printf '%s\t%s\n' "$PWD/bench/unseen_rigs/$file" "$rest" >> "$TMP/list.tsv"
  else
    missing+=("$(basename "$file")")
  fi
done < "$LIST"
mkdir -p "$TMP/bvh" results/unseen_rigs
"$A" eval rigs "$TMP/list.tsv" --tokenizer "$TOK" --generator "$GEN" --threads "${THREADS:-2}" \
  --bvh-dir "$TMP/bvh" -o "$TMP/table.md" > /dev/null
for recon in "$TMP"/bvh/*.reconstructed.bvh; do
  stem="$(basename "$recon" .reconstructed.bvh)"
  src="$(grep -o "[^	]*/$stem.bvh" "$TMP/list.tsv" | head -1)"
  files=("$src" "$recon")
  labels=(--label "file" --label "reconstructed")
  if [ -f "$TMP/bvh/$stem.walk.bvh" ]; then
    files+=("$TMP/bvh/$stem.walk.bvh")
    labels+=(--label "generated walk")
  fi
  "$A" render "${files[@]}" "${labels[@]}" --title "$stem" --sheet 5 --size 900x420 \
    -o "results/unseen_rigs/$stem.png" > /dev/null
done
{
  echo "# Unseen rigs: third-party BVH files beside plain baselines"
  echo
  echo "Written by \`bash scripts/eval-unseen-rigs.sh $TOK $GEN\` on $(date -u +%Y-%m-%d)."
  echo "The files (bench/unseen_rigs/SOURCES.md: source, licence, checksum) come from public"
  echo "repositories and Debian's assimp-testmodels; none is in the training data."
  echo
  echo "- **recon %h**: mean distance of every joint and End Site between the file and its"
  echo "  reconstruction (tokenize + detokenize onto the same rig), each taken from its frame's root"
  echo "  in world axes (the pose with its heading kept), in % of the rig height. **mean pose %h**:"
  echo "  the same for the clip holding each joint's mean local rotation, its root turning as in the"
  echo "  file. **ratio** = recon / mean pose (targets: humans <= 0.5, creatures <= 0.8). **recon"
  echo "  world %h**: the reconstruction's error with the integrated path too."
  echo "- **retarget**: SAME's error (mean squared position error / height^2 x 1000) of retargeting"
  echo "  onto the same rig with arms x1.25, legs x0.85 and the rest x1.1; copying the rotations is"
  echo "  the ground truth there (0). Target <= 2.0."
  echo "- **walk arm hang**: mean height of the shoulders (where the arms hang from) above the"
  echo "  hands in a generated 4 s walk (\"a person walks forward\", seed 1), in rig heights; in"
  echo "  brackets the file's own clip. Target >= 0.15. **walk ground gap**: largest distance of"
  echo "  the lowest joint from the rig's ground over the walk, in rig heights (target <= 0.15 for"
  echo "  creatures)."
  echo
  cat "$TMP/table.md"
  if [ ${#missing[@]} -gt 0 ]; then
    echo
    echo "Not present here (kept out of git by their licence; SOURCES.md has their checksums):"
    echo "${missing[*]}"
  fi
  echo
  echo "Contact sheets: results/unseen_rigs/NAME.png (rows: the file, its reconstruction, the"
  echo "generated walk)."
} > results/unseen_rigs.md.tmp
mv results/unseen_rigs.md.tmp results/unseen_rigs.md
echo "wrote results/unseen_rigs.md"

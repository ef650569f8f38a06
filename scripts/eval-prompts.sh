#!/usr/bin/env bash
# Writes results/generator_prompts.md: the plain-language benchmark (bench/plain_language/
# prompts.tsv, hand-written prompts nobody trained on, each with a kinematic check) generated
# on three human rigs (Bandai and ACCAD, trained on; a DFKI rig nobody trained on) and three
# creatures (the fox and the horse, trained on; the zero-shot wolf), seeds 0..SEEDS-1.
#   bash scripts/eval-prompts.sh [TOKENIZER] [GENERATOR]     (SEEDS=N, default 2; THREADS=T)
set -euo pipefail
cd "$(dirname "$0")/.."
TOK="${1:-models/tokenizer.h5}"
GEN="${2:-models/generator.h5}"
source scripts/lib.sh
A="$(anyrig_program)"
DATA=../shared/data
HUMANS="examples/rigs/human_bandai_walk.bvh,examples/rigs/human_accad_walk.bvh,bench/unseen_rigs/files/dfki_fk_jnt_walk.bvh"
CREATURES="examples/rigs/fox_walk.bvh,$DATA/quaternius/Horse__Walk.bvh,$DATA/quaternius/Wolf__Idle.bvh"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
start=$(date +%s)
"$A" eval prompts bench/plain_language/prompts.tsv --human "$HUMANS" --creature "$CREATURES" \
  --seeds "${SEEDS:-2}" --tokenizer "$TOK" --generator "$GEN" --threads "${THREADS:-2}" \
  -o "$TMP/report.md" > /dev/null
took=$(( $(date +%s) - start ))
{
  echo "# Generator: the plain-language benchmark"
  echo
  echo "Written by \`bash scripts/eval-prompts.sh $TOK $GEN\` on $(date -u +%Y-%m-%d) (seeds 0..$(( ${SEEDS:-2} - 1 )), $took s)."
  echo "Prompts: \`bench/plain_language/prompts.tsv\` (written by hand the way people type; none a"
  echo "near copy of a training caption). Rigs: Bandai and ACCAD (trained on), \`dfki_fk_jnt_walk\`"
  echo "(a third-party rig nobody trained on); the fox and the horse (trained on), the wolf"
  echo "(zero-shot species). Checks: \`bench/plain_language/README.md\`."
  echo
  cat "$TMP/report.md"
} > results/generator_prompts.md
echo "wrote results/generator_prompts.md"

#!/usr/bin/env bash
# Writes results/weight_average.md: is the mean of a run's last checkpoints a better model than
# its last checkpoint? Scores the last checkpoint alone and the mean of the last 2, 3, ... of
# them (`anyrig model average`) on the Bandai ds2 test takes, the zero-shot species and the
# retargeting variants.
#   bash scripts/weight-average-experiment.sh CHECKPOINT... (oldest first; THREADS=T, default 2;
#   ANYRIG_BUILD_DIR: the build folder, default build)
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: $0 CHECKPOINT CHECKPOINT... (oldest first)" >&2; exit 2; }
source scripts/lib.sh
A="$(anyrig_program)"
T=(--threads "${THREADS:-2}")
[ -x "$A" ] || bash scripts/build.sh
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
CKS=("$@")
N=${#CKS[@]}

# One table row: Bandai JR, RT, JPL (cm), zero-shot JPL (%h), retargeting internal / cross.
score() {
  local model="$1" label="$2"
  "$A" eval tokenizer "${T[@]}" --model "$model" --split test --source bandai-ds2 > "$TMP/b.md" 2> /dev/null
  "$A" eval tokenizer "${T[@]}" --model "$model" --split zeroshot > "$TMP/z.md" 2> /dev/null
  "$A" eval tokenizer "${T[@]}" --model "$model" --split test --source bandai-ds2 --max-clips 20 \
    --retarget > "$TMP/r.md" 2> /dev/null
  local b z r
  b=$(grep -m1 '^| bandai-ds2 |' "$TMP/b.md" | awk -F'|' '{gsub(/ /,""); print $4" | "$5" | "$9}')
  z=$(grep -m1 '^| \*\*all\*\* |' "$TMP/z.md" | awk -F'|' '{gsub(/ /,""); print $8}')
  r=$(grep -o 'relative to the root in each frame: internal [0-9.]*, cross [0-9.]*' "$TMP/r.md" |
      awk '{print $9" / "$11}' | tr -d ',')
  echo "| $label | $b | $z | $r |"
}

{
  echo "# Weight averaging over checkpoints"
  echo
  echo "Written by \`bash scripts/weight-average-experiment.sh\` on $(date -u +%Y-%m-%d), on the"
  echo "checkpoints (newest last):"
  echo
  # the mean of all of them names their steps ("mean of steps 2299 2486 ..."), in order
  read -r -a STEPS <<< "$("$A" model average "${CKS[@]}" -o "$TMP/mean.h5" 2>&1 |
                          sed -n 's/.*(mean of steps \(.*\))$/\1/p')"
  for i in "${!CKS[@]}"; do
    echo "- ${CKS[$i]} (step ${STEPS[$i]})"
  done
  echo
  echo "JR in rad, RT and zero-shot JPL in %h, JPL in cm; retargeting root-relative (x1e-3)."
  echo "The means take the codebooks of the newest checkpoint."
  echo
  echo "| model | Bandai JR | Bandai RT | Bandai JPL | zero-shot JPL | retargeting int / cross |"
  echo "|---|---|---|---|---|---|"
  score "${CKS[$((N - 1))]}" "last checkpoint"
  for k in $(seq 2 "$N"); do
    "$A" model average "${CKS[@]: -$k}" -o "$TMP/mean.h5" 2> /dev/null
    score "$TMP/mean.h5" "mean of the last $k"
  done
} > "$TMP/out.md"
mkdir -p results
mv "$TMP/out.md" results/weight_average.md
echo "wrote results/weight_average.md"

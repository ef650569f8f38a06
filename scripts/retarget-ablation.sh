#!/usr/bin/env bash
# The measurement behind the retargeting augmentation (train/rig_variants.h): the shipped
# tokenizer continued for STEPS steps twice, from the same weights with the same seed and
# data, once with half the sub-batches retargeted onto rig variants
# (configs/tokenizer/experiments/small_variants.yaml) and once without (the same config with
# train.retarget_share 0), then both scored by `anyrig eval tokenizer`: the Bandai ds2 test
# clips with --retarget (20 clips, as scripts/eval-tokenizer.sh) and the CMU cross split.
# Writes results/retarget-ablation.md.
#   bash scripts/retarget-ablation.sh STEPS [OUT]
# ARMS="variants plain" picks the runs to train (side by side, 1 LibTorch thread each); an
# arm whose OUT/ARM/model.h5 exists is not trained again. EVAL=0 skips the scoring.
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:?usage: retarget-ablation.sh STEPS [OUT]}"
OUT="${2:-runs/retarget-ablation}"
source scripts/lib.sh
A="$(anyrig_program)"
install_debian_package python3 "to read the reports" python3
mkdir -p "$OUT"
sed 's/^  retarget_share: .*/  retarget_share: 0.0/' configs/tokenizer/experiments/small_variants.yaml > "$OUT/plain.yaml"
cp configs/tokenizer/experiments/small_variants.yaml "$OUT/variants.yaml"
pids=()
for arm in ${ARMS:-variants plain}; do
  [ -f "$OUT/$arm/model.h5" ] && continue
  "$A" train tokenizer --config "$OUT/$arm.yaml" --init-from models/tokenizer.h5 --out "$OUT/$arm" \
    --steps "$STEPS" --seed 1 --threads 1 --quiet --cache "$OUT/corpus.h5" > "$OUT/$arm.out" 2>&1 &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
[ "${EVAL:-1}" = 1 ] || exit 0
score() {  # model name
  "$A" eval tokenizer --threads "${THREADS:-2}" --model "$1" --split test --source bandai-ds2 \
    --max-clips 20 --retarget -o "$OUT/$2.test.md" > /dev/null
  "$A" eval tokenizer --threads "${THREADS:-2}" --model "$1" --split cross -o "$OUT/$2.cross.md" > /dev/null
}
score models/tokenizer.h5 shipped
for arm in variants plain; do score "$OUT/$arm/model.h5" "$arm"; done
row() {  # name label: the "all" rows and the retargeting line of the two reports
  python3 - "$OUT/$1.test.md" "$OUT/$1.cross.md" "$2" <<'PY'
import re, sys
def all_row(path):
    for line in open(path):
        if line.startswith("| **all**"):
            return [c.strip() for c in line.split("|")[1:-1]]
test, cross = all_row(sys.argv[1]), all_row(sys.argv[2])
text = open(sys.argv[1]).read()
g = re.search(r"\) ([0-9.]+), cross \(.*?\) ([0-9.]+); relative to the root in each frame: "
              r"internal ([0-9.]+), cross ([0-9.]+)", text)
print(f"| {sys.argv[3]} | {test[2]} | {test[6]} | {test[7]} | {cross[5]} | {cross[7]} | "
      f"{g[3]} / {g[4]} | {g[1]} / {g[2]} |")
PY
}
{
  echo "# Retargeting augmentation: with and without rig variants"
  echo
  echo "Written by \`bash scripts/retarget-ablation.sh $STEPS $OUT\` on $(date -u +%Y-%m-%d)."
  echo "Both runs start from models/tokenizer.h5 and train $STEPS steps (batch 16, seed 1);"
  echo "they differ only in train.retarget_share (0.5 against 0)."
  echo
  echo "Bandai: the 20 ds2 test clips the retargeting error is measured on (all 70: scripts/eval-tokenizer.sh)."
  echo "Retargeting error (x1e-3, SAME's): internal (bone lengths) / cross (joints inserted, renamed)."
  echo
  echo "| model | Bandai JR (rad) | Bandai JPL (%h) | Bandai JPL (cm) | CMU cross JP (cm) | CMU cross JPL (cm) | retargeting, root-relative | retargeting, global |"
  echo "|---|---|---|---|---|---|---|---|"
  row shipped "shipped (start of both)"
  row variants "+ $STEPS steps with rig variants"
  row plain "+ $STEPS steps without"
  echo
  for arm in variants plain; do
    echo "## $arm: validation during training"
    echo
    grep "^validate step" "$OUT/$arm/train.log" | tail -4 | sed 's/^/    /'
    echo
  done
} > results/retarget-ablation.md
cat results/retarget-ablation.md

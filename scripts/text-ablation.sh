#!/usr/bin/env bash
# The measurement behind the semantic modulation's text (X_t, the joint descriptions): the
# `small` tokenizer trained from scratch twice for STEPS steps with the same seed and data,
# once as configured and once with model.text off (the modulation then sees z_s, the joint
# positions' code, only), side by side with 1 LibTorch thread each, then both scored by
# `anyrig eval tokenizer` on the test split and on the zero-shot species. Writes
# results/text_ablation.md.
#   bash scripts/text-ablation.sh STEPS [OUT]
# An arm whose OUT/ARM/model.h5 exists is not trained again. EVAL=0 skips the scoring.
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:?usage: text-ablation.sh STEPS [OUT]}"
OUT="${2:-runs/text-ablation}"
A=build/app/anyrig
[ -x "$A" ] || bash scripts/build.sh
if ! command -v python3 > /dev/null; then  # reads the reports into the table
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "text-ablation: installing python3 (Debian) to read the reports" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq python3
fi
mkdir -p "$OUT"
cp configs/tokenizer/small.yaml "$OUT/text.yaml"
sed 's/^model:$/model:\n  text: false/' configs/tokenizer/small.yaml > "$OUT/no_text.yaml"
grep -q "^  text: false" "$OUT/no_text.yaml" || { echo "text-ablation: could not switch text off" >&2; exit 1; }
# The shared feature cache is made once, before the two runs read it.
[ -f "$OUT/corpus.h5" ] || "$A" train tokenizer --config "$OUT/text.yaml" --out "$OUT/cache-only" \
  --steps 0 --quiet --cache "$OUT/corpus.h5" > "$OUT/cache.out" 2>&1
pids=()
for arm in text no_text; do
  [ -f "$OUT/$arm/model.h5" ] && continue
  ( start=$(date +%s)
    "$A" train tokenizer --config "$OUT/$arm.yaml" --out "$OUT/$arm" --steps "$STEPS" --seed 1 \
      --threads 1 --quiet --cache "$OUT/corpus.h5" > "$OUT/$arm.out" 2>&1
    echo $(( ($(date +%s) - start) / 60 )) > "$OUT/$arm.minutes" ) &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
[ "${EVAL:-1}" = 1 ] || exit 0
for arm in text no_text; do
  "$A" eval tokenizer --threads "${THREADS:-2}" --model "$OUT/$arm/model.h5" --split test \
    -o "$OUT/$arm.test.md" > /dev/null
  "$A" eval tokenizer --threads "${THREADS:-2}" --model "$OUT/$arm/model.h5" --split zeroshot \
    -o "$OUT/$arm.zeroshot.md" > /dev/null
done
row() {  # arm label: JR and JPL of the test groups, JPL of each zero-shot species and of all
  python3 - "$OUT/$1.test.md" "$OUT/$1.zeroshot.md" "$2" "$(cat "$OUT/$1.minutes" 2>/dev/null || echo '?')" <<'PY'
import sys
def rows(path):  # the first table of a report: the model's rows by group
    out = {}
    for line in open(path):
        if line.startswith("rest-pose baseline"):
            break
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) == 10 and cells[0] not in ("group", "---"):
            out[cells[0]] = cells
    return out
test, zero = rows(sys.argv[1]), rows(sys.argv[2])
b, a = test["bandai-ds2"], test["accad"]
species = " / ".join(zero[s][6] for s in sorted(zero) if s != "**all**")
print(f"| {sys.argv[3]} | {b[2]} | {b[7]} | {a[7]} | {zero['**all**'][6]} | {species} | {sys.argv[4]} |")
PY
}
species=$(python3 - "$OUT/text.zeroshot.md" <<'PY'
import sys
names = []
for line in open(sys.argv[1]):
    if line.startswith("rest-pose baseline"):
        break
    cells = [c.strip() for c in line.split("|")[1:-1]]
    if len(cells) == 10 and cells[0] not in ("group", "---", "**all**"):
        names.append(cells[0])
print(" / ".join(sorted(names)))
PY
)
{
  echo "# Semantic modulation: with and without the joint descriptions' text"
  echo
  echo "Written by \`bash scripts/text-ablation.sh $STEPS $OUT\` on $(date -u +%Y-%m-%d)."
  echo "Both runs train configs/tokenizer/small.yaml from scratch for $STEPS steps (batch 16,"
  echo "seed 1, the same data and feature cache, side by side on 1 thread each); they differ"
  echo "only in model.text (off: the modulation's condition is z_s alone)."
  echo
  echo "| model | Bandai JR (rad) | Bandai JPL (cm) | ACCAD JPL (cm) | zero-shot JPL (%h) | per species: $species (%h) | minutes |"
  echo "|---|---|---|---|---|---|---|"
  row text "with text (as shipped)"
  row no_text "without text"
  echo
  echo "## with text: training log, last lines"
  echo; tail -4 "$OUT/text/train.log" | sed 's/^/    /'
  echo
  echo "## without text: training log, last lines"
  echo; tail -4 "$OUT/no_text/train.log" | sed 's/^/    /'
} > results/text_ablation.md
cat results/text_ablation.md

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
source scripts/lib.sh
A="$(anyrig_program)"
install_debian_package python3 "to read the reports" python3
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
# The table: JR and JPL of the test groups, JPL of all zero-shot species and of each.
table() {
  python3 - "$OUT" "$(cat "$OUT/text.minutes" 2>/dev/null || echo '?')" \
    "$(cat "$OUT/no_text.minutes" 2>/dev/null || echo '?')" <<'PY'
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
out = sys.argv[1]
arms = [("text", "with text (as shipped)", sys.argv[2]), ("no_text", "without text", sys.argv[3])]
species = sorted(s for s in rows(f"{out}/text.zeroshot.md") if s != "**all**")
print(f"| model | Bandai JR (rad) | Bandai JPL (cm) | ACCAD JPL (cm) | zero-shot JPL (%h) | "
      f"per species: {' / '.join(species)} (%h) | minutes |")
print("|---|---|---|---|---|---|---|")
for arm, label, minutes in arms:
    test, zero = rows(f"{out}/{arm}.test.md"), rows(f"{out}/{arm}.zeroshot.md")
    b, a = test["bandai-ds2"], test["accad"]
    per = " / ".join(zero[s][6] for s in species)
    print(f"| {label} | {b[2]} | {b[7]} | {a[7]} | {zero['**all**'][6]} | {per} | {minutes} |")
PY
}
{
  echo "# Semantic modulation: with and without the joint descriptions' text"
  echo
  echo "Written by \`bash scripts/text-ablation.sh $STEPS $OUT\` on $(date -u +%Y-%m-%d)."
  echo "Both runs train configs/tokenizer/small.yaml from scratch for $STEPS steps (batch 16,"
  echo "seed 1, the same data and feature cache, side by side on 1 thread each); they differ"
  echo "only in model.text (off: the modulation's condition is z_s alone)."
  echo
  table
  echo
  echo "## with text: training log, last lines"
  echo; tail -4 "$OUT/text/train.log" | sed 's/^/    /'
  echo
  echo "## without text: training log, last lines"
  echo; tail -4 "$OUT/no_text/train.log" | sed 's/^/    /'
} > results/text_ablation.md
cat results/text_ablation.md

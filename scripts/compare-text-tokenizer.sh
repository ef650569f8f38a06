#!/usr/bin/env bash
# Broad tokenizer check beyond the committed references: the JavaScript tokenizer and
# `anyrig text embed --ids` on COUNT seeded random strings; prints how many differ, how many of
# those contain combining marks (U+0300-U+036F), and the first few.
#   scripts/compare-text-tokenizer.sh [COUNT] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
COUNT="${1:-3000}"
SEED="${2:-12345}"
JS=third_party/npm/use-lite/js
ANYRIG="${ANYRIG_BUILD_DIR:-build}/app/anyrig"
[ -d "$JS/node_modules/@energetic-ai/embeddings" ] || bash scripts/make_text_references.sh
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
NODE_PATH="$PWD/$JS/node_modules" node scripts/compare_text_tokenizer.cjs \
  "${ANYRIG_SHARED_DIR:-../shared}/data/manifest.jsonl" "$COUNT" "$SEED" "$OUT/strings"
"$ANYRIG" text embed --ids --file "$OUT/strings.txt" > "$OUT/strings.cc.txt"
paste -d'\t' "$OUT/strings.js.txt" "$OUT/strings.cc.txt" "$OUT/strings.txt" |
  awk -F'\t' '$1 != $2' > "$OUT/differ.tsv" || true
DIFFER=$(wc -l < "$OUT/differ.tsv")
MARKS=$(cut -f3 "$OUT/differ.tsv" | grep -c -P '[\x{0300}-\x{036F}]' || true)
echo "tokenizer: $DIFFER of $COUNT strings differ from the JavaScript ids ($MARKS with combining marks)"
head -5 "$OUT/differ.tsv" | awk -F'\t' '{print "  text: " $3 "\n    js:     " $1 "\n    anyrig: " $2}'

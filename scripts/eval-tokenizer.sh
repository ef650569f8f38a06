#!/usr/bin/env bash
# Writes results/tokenizer.md: `anyrig eval tokenizer` on the test, zeroshot and cross splits
# (JR, RT, JP, FS, GP beside the rest-pose baseline) and the retargeting error on rig
# variants, for the model given (default: the shipped models/tokenizer.h5).
#   bash scripts/eval-tokenizer.sh [MODEL] [MAX_CLIPS]      (THREADS=T: LibTorch threads, default 2;
#   ANYRIG_BUILD_DIR: the build folder, default build)
set -euo pipefail
cd "$(dirname "$0")/.."
MODEL="${1:-models/tokenizer.h5}"
MAX="${2:-1000}"
source scripts/lib.sh
A="$(anyrig_program)"
T=(--threads "${THREADS:-2}")
[ -x "$A" ] || bash scripts/build.sh
OUT=results/tokenizer.md
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
"$A" eval tokenizer "${T[@]}" --model "$MODEL" --split test --max-clips "$MAX" -o "$TMP/test.md" > /dev/null
"$A" eval tokenizer "${T[@]}" --model "$MODEL" --split zeroshot --max-clips "$MAX" -o "$TMP/zeroshot.md" > /dev/null
"$A" eval tokenizer "${T[@]}" --model "$MODEL" --split cross --max-clips "$MAX" -o "$TMP/cross.md" > /dev/null
"$A" eval tokenizer "${T[@]}" --model "$MODEL" --split test --source bandai-ds2 --max-clips 20 --retarget \
  -o "$TMP/retarget.md" > /dev/null
{
  echo "# Tokenizer metrics"
  echo
  echo "Written by \`bash scripts/eval-tokenizer.sh $MODEL $MAX\` on $(date -u +%Y-%m-%d)."
  echo "JR: mean geodesic angle of local rotations (joints with children). RT: root XZ error."
  echo "JP: mean joint position error of the world path (window outputs integrated from the"
  echo "clip's start). FS: horizontal speed of joints where the source is in contact. GP: depth of"
  echo "the lowest joint under the ground. %h = percent of the rig height."
  echo
  echo "## test split (held-out takes of trained rigs)"
  echo; cat "$TMP/test.md"; echo
  echo "## zeroshot split (never-trained species: wolf, stag, velociraptor, spider, dragon, eagle, zebra, a two-legged robot)"
  echo; cat "$TMP/zeroshot.md"; echo
  echo "## cross split (CMU rigs, never trained on)"
  echo; cat "$TMP/cross.md"; echo
  echo "## retargeting error (Bandai ds2 test takes onto rig variants with known ground truth)"
  echo; grep -i -A2 "^retargeting error" "$TMP/retarget.md" || echo "(none)"; echo
  echo "## The paper's figures (SATA, ICML 2026), for scale"
  echo
  echo "| setting | JR | JP |"
  echo "|---|---|---|"
  echo "| AT-HumanML3D, trained on it | 0.0568 | 1.36 |"
  echo "| AT-AniMo4D, trained on it | 0.3901 | 4.51 |"
  echo "| AT-AniMo4D zero-shot from HumanML3D | 0.4855 | 34.6 |"
  echo "| retargeting, RVQ: internal / cross | 1.12 / 0.97 | |"
} > "$TMP/all.md"
mkdir -p results
mv "$TMP/all.md" "$OUT"
echo "wrote $OUT"

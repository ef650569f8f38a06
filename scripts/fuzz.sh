#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan) in build-fuzz/ and runs
# each for SECONDS (default 60), seeded with the real files: the BVH files of ../shared/data
# and examples/, the YAML configs and rig profiles, the description overrides, the manifest's
# lines. Findings land in build-fuzz/findings/<target>/ (crash-*, leak-*, timeout-*); a
# target's exit code is non-zero when it found one.
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-60}"
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(bvh_fuzz rig_profile_fuzz descriptions_fuzz manifest_fuzz config_fuzz)
B=build-fuzz
cmake -S . -B "$B" -DANYRIG_FUZZ=ON -DANYRIG_WITH_TORCH=OFF -DANYRIG_BUILD_TESTS=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ > /dev/null
cmake --build "$B" -j "$(nproc)" --target "${TARGETS[@]}" > /dev/null
DATA=../shared/data
seed() {  # target folder
  mkdir -p "$2"
  case "$1" in
    bvh_fuzz)
      # the small files (the fuzzer mutates better from short inputs), every rig once
      find "$DATA" examples tests -name '*.bvh' -size -64k 2>/dev/null | head -200 | while read -r f; do
        cp "$f" "$2/$(echo "$f" | tr '/' '_')"; done || true ;;
    rig_profile_fuzz) cp configs/rigs/*.yaml "$2/" ;;
    descriptions_fuzz) cp configs/describer/*.yaml "$2/" 2>/dev/null || true
      find results -name '*.yaml' 2>/dev/null | head -20 | while read -r f; do cp "$f" "$2/"; done || true ;;
    manifest_fuzz) head -40 "$DATA/manifest.jsonl" | split -l 4 - "$2/manifest_" ;;
    config_fuzz) for f in configs/tokenizer/*.yaml configs/generator/*.yaml; do
        cp "$f" "$2/$(echo "$f" | tr '/' '_')"; done ;;
  esac
}
status=0
for t in "${TARGETS[@]}"; do
  corpus="$B/corpus/$t"
  findings="$B/findings/$t"
  mkdir -p "$findings"
  [ -d "$corpus" ] || seed "$t" "$corpus"
  echo "== $t: $SECONDS_EACH s from $(ls "$corpus" | wc -l) inputs"
  if ! "$B/tests/fuzz/$t" -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -timeout=10 \
      -max_len=65536 -artifact_prefix="$findings/" -print_final_stats=1 "$corpus" \
      > "$findings/log.txt" 2>&1; then
    echo "   FOUND: $(ls "$findings" | grep -v log.txt | head -3 || true) (log: $findings/log.txt)"
    status=1
  fi
  grep -E "stat::number_of_executed_units|cov: " "$findings/log.txt" | tail -2 | sed 's/^/   /' || true
done
exit $status

#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan) in build-fuzz/ and runs
# each for SECONDS (default 60), seeded with the real files: the BVH files of ../shared/data
# and examples/, the YAML configs and rig profiles, the description overrides, the manifest's
# lines; the HDF5 loaders with a tiny tokenizer and generator (model, float16 model and
# checkpoint), token files and cut-off copies of the shipped models, all made by build/app/anyrig
# (scripts/build.sh runs first when it is missing). Findings land in build-fuzz/findings/<target>/ (crash-*, leak-*, timeout-*); a
# target's exit code is non-zero when it found one.
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]
# FUZZ_NO_BUILD=1 skips the build (for several runs of this script side by side).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-60}"
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(bvh_fuzz rig_profile_fuzz descriptions_fuzz manifest_fuzz config_fuzz
                                     scene_fuzz model_fuzz tokens_fuzz)
B=build-fuzz
if [ "${FUZZ_NO_BUILD:-0}" != 1 ]; then
  cmake -S . -B "$B" -DANYRIG_FUZZ=ON -DANYRIG_BUILD_TESTS=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ > /dev/null
  cmake --build "$B" -j "$(nproc)" --target "${TARGETS[@]}" > /dev/null
fi
DATA=../shared/data
# Small real HDF5 files of every kind the loaders read, made by the project's own commands.
h5_seeds() {  # folder target
  [ -x build/app/anyrig ] || bash scripts/build.sh
  local w; w="$(mktemp -d)"
  mkdir -p "$w/data"
  cp examples/rigs/fox_walk.bvh examples/rigs/human_bandai_walk.bvh "$w/data/"
  echo "a fox walks" > "$w/data/fox_walk.txt"
  echo "a person walks" > "$w/data/human_bandai_walk.txt"
  local run=(--steps 1 --threads 1 --quiet --seed 1)
  build/app/anyrig train tokenizer --config configs/tokenizer/tiny.yaml --data "$w/data" --out "$w/tok" "${run[@]}" > /dev/null
  build/app/anyrig train tokenizer --config configs/tokenizer/tiny.yaml --data "$w/data" --out "$w/tok16" --half "${run[@]}" > /dev/null
  build/app/anyrig train generator --config configs/generator/tiny.yaml --tokenizer "$w/tok/model.h5" \
    --data "$w/data" --out "$w/gen" "${run[@]}" > /dev/null
  build/app/anyrig tokenize examples/rigs/fox_walk.bvh --model "$w/tok/model.h5" -o "$w/fox_tokens.h5" > /dev/null
  case "$2" in
    model_fuzz)
      cp "$w/tok/model.h5" "$1/tokenizer.h5"; cp "$w/tok/checkpoint.h5" "$1/tokenizer_checkpoint.h5"
      cp "$w/tok16/model.h5" "$1/tokenizer_half.h5"
      cp "$w/gen/model.h5" "$1/generator.h5"; cp "$w/gen/checkpoint.h5" "$1/generator_checkpoint.h5"
      head -c 65536 models/tokenizer.h5 > "$1/shipped_tokenizer_cut.h5"
      head -c 65536 models/generator.h5 > "$1/shipped_generator_cut.h5" ;;
    tokens_fuzz)
      cp "$w/fox_tokens.h5" "$1/"; cp "$w/gen/tokens_loop4.h5" "$1/"
      cp "$w/tok/model.h5" "$1/not_tokens_a_model.h5" ;;
  esac
  rm -rf "$w"
}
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
    scene_fuzz) cp examples/characters/*.glb "$2/"; cp tests/fuzz/regressions/scene_fuzz/* "$2/" 2>/dev/null || true ;;
    config_fuzz) for f in configs/tokenizer/*.yaml configs/generator/*.yaml; do
        cp "$f" "$2/$(echo "$f" | tr '/' '_')"; done ;;
    model_fuzz|tokens_fuzz) h5_seeds "$2" "$1" ;;
  esac
}
status=0
for t in "${TARGETS[@]}"; do
  corpus="$B/corpus/$t"
  findings="$B/findings/$t"
  mkdir -p "$findings"
  [ -d "$corpus" ] || seed "$t" "$corpus"
  echo "== $t: $SECONDS_EACH s from $(ls "$corpus" | wc -l) inputs"
  max_len=65536
  [ "$t" != model_fuzz ] || max_len=1048576  # a tiny checkpoint is 1 MB
  extra=() asan="${ASAN_OPTIONS:-}"
  # the example character is 590 kB; Debian's assimp 5.2 leaks inside its own glTF parser on
  # some damaged files (found 2026-12-19, not our code), so leaks are not checked here
  [ "$t" != scene_fuzz ] || { max_len=1048576; extra=(-detect_leaks=0); asan="detect_leaks=0"; }
  if ! ASAN_OPTIONS="$asan" "$B/tests/fuzz/$t" -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -timeout=10 \
      -max_len="$max_len" "${extra[@]}" -artifact_prefix="$findings/" -print_final_stats=1 "$corpus" \
      > "$findings/log.txt" 2>&1; then
    echo "   FOUND: $(ls "$findings" | grep -v log.txt | head -3 || true) (log: $findings/log.txt)"
    status=1
  fi
  grep -E "stat::number_of_executed_units|cov: " "$findings/log.txt" | tail -2 | sed 's/^/   /' || true
done
exit $status

#!/usr/bin/env bash
# The suite's LibTorch-free part (skeleton, render, app: the BVH reader and writer, rig
# profiles, describer, manifests, features, the renderer and the CLI's own parsing) built with
# AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/ and run. The LibTorch parts are
# left out: Debian's LibTorch is not instrumented, and ASan inside its OpenMP threads reports
# its allocations, not ours; every parser of user files lives in skeleton/ and runs here.
set -euo pipefail
cd "$(dirname "$0")/.."
B=build-asan
FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S . -B "$B" -DANYRIG_WITH_TORCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_C_FLAGS="$FLAGS" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" > /dev/null
cmake --build "$B" -j "$(nproc)" > "$B/build.log" 2>&1 || { tail -40 "$B/build.log"; exit 1; }
cd "$B" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --output-on-failure -j "$(nproc)" --timeout 900

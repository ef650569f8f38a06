#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every GoogleTest through CTest,
# then the LibTorch-free part again under ASan + UBSan (scripts/test-sanitizers.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
(cd build && ctest --output-on-failure -j 2 --timeout 900)
bash scripts/test-sanitizers.sh

#!/usr/bin/env bash
# Configures and builds anyrig (Release) into build/, then runs each scripts/prepare-*.sh step
# (one-time conversions such as the text encoder weights; each skips itself when done).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.log 2>&1 || { cat build.log; exit 1; }
cmake --build build -j "$(nproc)" 2>&1 | tee -a build.log | grep -E "error|warning: unused|Error" || true
[ "${PIPESTATUS[0]}" -eq 0 ] || { tail -50 build.log; exit 1; }
for step in scripts/prepare-*.sh; do
  [ -e "$step" ] && bash "$step"
done
echo "build: ok (build/app/anyrig)"

#!/usr/bin/env bash
# Configures and builds anyrig (Release) into build/, then runs each scripts/prepare-*.sh step
# (one-time conversions such as the text encoder weights; each skips itself when done).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.log 2>&1 || { cat build.log; exit 1; }
status=0
cmake --build build -j "$(nproc)" >> build.log 2>&1 || status=$?
grep -E "error|warning: unused|Error" build.log || true
[ "$status" -eq 0 ] || { tail -50 build.log; echo "build: FAILED" >&2; exit 1; }
for step in scripts/prepare-*.sh; do
  [ -e "$step" ] && bash "$step"
done
echo "build: ok (build/app/anyrig)"

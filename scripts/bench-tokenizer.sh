#!/usr/bin/env bash
# Tokenizer benchmark: anyrig's C++ training step and tokenization (`anyrig bench tokenizer`)
# beside the Python peer (../shared/bench/peer_sata.py) on the same batch shape, in one run,
# alternating the two (and anyrig once more with ANYRIG_FUSED_ATTENTION=0, LibTorch's bmm
# attention, for the kernel's own effect); writes results/tokenizer_bench.md with the JSON results, the ratios,
# the GEMM rate of the machine and a profile of the C++ step.
#
#   bash scripts/bench-tokenizer.sh                 # widths 64 and 128, 2 repeats, 5 steps
#   BENCH_STEPS=2 BENCH_WIDTHS=64 bash scripts/bench-tokenizer.sh
#
# Environment: BENCH_STEPS (timed steps per run, default 5), BENCH_WIDTHS (default "64 128"),
# BENCH_REPEATS (default 2), BENCH_THREADS (default 2), BENCH_OUT (default
# results/tokenizer_bench.md), ANYRIG_BUILD_DIR (default build), ANYRIG_SHARED_DIR (default
# the shared folder beside the repository). OPENBLAS_* variables are left as they are.
set -euo pipefail
SHARED="${ANYRIG_SHARED_DIR:-$(dirname "$0")/../../shared}"
PEER="$(cd "$SHARED/bench" && pwd)/peer_sata.py"
cd "$(dirname "$0")/.."
BUILD="${ANYRIG_BUILD_DIR:-build}"
STEPS="${BENCH_STEPS:-5}"
WIDTHS="${BENCH_WIDTHS:-64 128}"
REPEATS="${BENCH_REPEATS:-2}"
THREADS="${BENCH_THREADS:-2}"
OUT="${BENCH_OUT:-results/tokenizer_bench.md}"
SHAPE=(--threads "$THREADS" --batch 8 --frames 64 --joints 24 --steps "$STEPS")

if ! /usr/bin/python3 -c 'import torch' 2>/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "bench-tokenizer: installing python3-torch (Debian) for the peer" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq python3-torch
fi
BUILD_LOG="$(mktemp)"
if ! { [ -f "$BUILD/CMakeCache.txt" ] || cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release; } \
    > "$BUILD_LOG" 2>&1 ||
   ! cmake --build "$BUILD" -j "$(nproc)" --target anyrig anyrig_torch bench_gemm_torch \
    >> "$BUILD_LOG" 2>&1; then
  tail -30 "$BUILD_LOG" >&2
  echo "bench-tokenizer: build failed (log: $BUILD_LOG)" >&2
  exit 1
fi
rm -f "$BUILD_LOG"

LOAD_BEFORE="$(cut -d' ' -f1 /proc/loadavg)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
RUNS="$WORK/runs.jsonl"
: > "$RUNS"
PROFILE_CMD=""
for width in $WIDTHS; do
  # the small config at this width (heads, blocks, bottleneck as the peer has them)
  config="$WORK/width$width.yaml"
  sed -E "s/^(  width:) .*/\1 $width/; s/^name: .*/name: small-w$width/" \
    configs/tokenizer/small.yaml > "$config"
  for repeat in $(seq 1 "$REPEATS"); do
    profile=()
    if [ "$repeat" -eq 1 ] && [ -z "$PROFILE_CMD" ]; then
      profile=(--profile "$WORK/profile.md")
      PROFILE_CMD="anyrig bench tokenizer --config configs/tokenizer/small.yaml ${SHAPE[*]} --profile FILE"
      [ "$width" -ne 64 ] && PROFILE_CMD="$PROFILE_CMD (width $width)"
    fi
    echo "bench-tokenizer: width $width, repeat $repeat/$REPEATS: anyrig, then the peer" >&2
    "$BUILD/app/anyrig" bench tokenizer --config "$config" "${SHAPE[@]}" "${profile[@]}" |
      sed "s/}\$/, \"repeat\": $repeat}/" >> "$RUNS"
    /usr/bin/python3 "$PEER" --width "$width" "${SHAPE[@]}" |
      sed "s/}\$/, \"repeat\": $repeat}/" >> "$RUNS"
    # the same C++ bench with LibTorch's bmm attention instead of the fused AVX2 kernel
    ANYRIG_FUSED_ATTENTION=0 "$BUILD/app/anyrig" bench tokenizer --config "$config" "${SHAPE[@]}" |
      sed "s/\"anyrig-cpp\"/\"anyrig-cpp-bmm\"/; s/}\$/, \"repeat\": $repeat}/" >> "$RUNS"
  done
done
"$BUILD/bench/bench_gemm_torch" > "$WORK/gemm.txt"
LOAD_AFTER="$(cut -d' ' -f1 /proc/loadavg)"

preliminary=""
if awk -v l="$LOAD_BEFORE" 'BEGIN { exit !(l > 0.5) }'; then
  preliminary="measured while other processes used the cores (load average $LOAD_BEFORE before the run, $LOAD_AFTER after); not final numbers"
fi
command="BENCH_STEPS=$STEPS BENCH_WIDTHS=\"$WIDTHS\" BENCH_REPEATS=$REPEATS BENCH_THREADS=$THREADS bash scripts/bench-tokenizer.sh"
dirty=""; git diff --quiet HEAD 2>/dev/null || dirty=" (with uncommitted changes)"
/usr/bin/python3 - "$WORK/meta.json" <<EOF
import json, platform, sys
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.machine())
json.dump({"date": "$(date -u '+%Y-%m-%d %H:%M UTC')", "machine": cpu, "cores": $(nproc),
           "commit": "$(git rev-parse --short HEAD 2>/dev/null || echo unknown)$dirty",
           "build_type": "$(sed -n 's/^CMAKE_BUILD_TYPE:STRING=//p' "$BUILD/CMakeCache.txt")",
           "load_before": "$LOAD_BEFORE", "preliminary": """$preliminary""",
           "openblas_coretype": "${OPENBLAS_CORETYPE:-(unset)}",
           "openblas_l2_size": "${OPENBLAS_L2_SIZE:-(unset)}",
           "command": """$command""", "profile_command": """$PROFILE_CMD"""},
          open(sys.argv[1], "w"))
EOF
mkdir -p "$(dirname "$OUT")"
/usr/bin/python3 bench/tokenizer_bench_report.py "$RUNS" "$WORK/gemm.txt" "$WORK/profile.md" \
  "$WORK/meta.json" "$OUT"
cat "$RUNS"
echo "bench-tokenizer: wrote $OUT" >&2

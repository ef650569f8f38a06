#!/usr/bin/env bash
# Checks anyrig's exported BVH files with a real consumer: Blender's BVH importer, headless.
# Exports a sample of rigs (the example rigs; humans from Bandai, CMU, ACCAD, CC3, Daz, salsa;
# Quaternius creatures) in keep-layout and portable mode with `anyrig bvh convert`, imports each
# file in Blender and checks the bone count, the frame count, and that both layouts give the
# same joint positions. Installs Blender (Debian package, large) when it is missing, so it is
# not part of CI; run it by hand after changing the BVH writer.
#   scripts/check_blender.sh [OUT_DIR]     (default out/blender_check)
set -euo pipefail
cd "$(dirname "$0")/.."
A=${ANYRIG:-build/app/anyrig}
out=${1:-out/blender_check}
data=${ANYRIG_DATA:-../shared/data}
[ -x "$A" ] || { echo "check_blender: $A is missing; run scripts/build.sh first" >&2; exit 1; }
if ! command -v blender > /dev/null; then
  echo "check_blender: installing blender (Debian package)" >&2
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends blender > /dev/null
fi
mkdir -p "$out"
files=(examples/rigs/*.bvh)
if [ -f "$data/manifest.jsonl" ]; then
  # The first clip of a few skeletons of every family.
  while IFS= read -r f; do files+=("$data/$f"); done < <(python3 - "$data/manifest.jsonl" <<'PY'
import json, sys
wanted = ['bandai', 'cmu', 'accad', 'cmu-cc3', 'cmu-daz', 'cmu-salsa', 'Spider', 'Wolf',
          'Velociraptor', 'Snake', 'Dolphin', 'Wasp', 'George', 'Stegosaurus', 'Frog']
first = {}
for line in open(sys.argv[1]):
    clip = json.loads(line)
    first.setdefault(clip['skeleton'], clip['file'])
for name in wanted:
    if name in first:
        print(first[name])
PY
)
fi
cases="$out/cases.tsv"
: > "$cases"
for f in "${files[@]}"; do
  name=$(basename "$f" .bvh)
  info=$("$A" bvh info "$f")
  joints=$(awk '/^joints:/ {print $2}' <<< "$info")
  frames=$(awk '/^frames:/ {print $2}' <<< "$info")
  "$A" bvh convert "$f" -o "$out/$name.keep.bvh" > /dev/null
  "$A" bvh convert "$f" --portable -o "$out/$name.portable.bvh" > /dev/null
  printf '%s\t%s\t%s\t%s\t%s\n' "$name" "$joints" "$frames" "$out/$name.keep.bvh" "$out/$name.portable.bvh" >> "$cases"
done
echo "check_blender: $(wc -l < "$cases") files, $(blender --version 2>/dev/null | head -1)"
set +e
blender -b --factory-startup --python scripts/check_blender.py -- "$cases" > "$out/blender.log" 2>&1
status=$?
set -e
grep '^CHECK' "$out/blender.log" | sed 's/^CHECK //' || true
if [ $status -ne 0 ]; then
  echo "check_blender: FAILED (exit $status; full log: $out/blender.log)" >&2
  grep -i -m5 'error\|traceback' "$out/blender.log" >&2 || true
  exit 1
fi
echo "check_blender: ok"

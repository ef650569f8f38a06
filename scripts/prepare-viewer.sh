#!/usr/bin/env bash
# Bundles three.js (from npm) into one classic script, third_party/npm/anyrig-three.js, which
# `anyrig view` inlines into its self-contained HTML pages (ES modules cannot be loaded from
# file:// pages, so a page with no server needs a plain script). Skips itself when done.
set -euo pipefail
self="$(cd "$(dirname "$0")" && pwd)/$(basename "$0")"
cd "$(dirname "$0")/.."
THREE_VERSION=0.187.0
ESBUILD_VERSION=0.28.2
dest=third_party/npm
bundle="$dest/anyrig-three.js"
# The stamp covers this script too: a changed entry list rebuilds the bundle.
stamp="three@$THREE_VERSION esbuild@$ESBUILD_VERSION $(sha1sum "$self" | cut -c1-12)"
if [ -s "$bundle" ] && [ "$(cat "$dest/.anyrig-stamp" 2>/dev/null)" = "$stamp" ]; then
  exit 0
fi
command -v npm > /dev/null || { echo "prepare-viewer: npm is missing (apt-get install npm)" >&2; exit 1; }
mkdir -p "$dest"
cd "$dest"
[ -f package.json ] || echo '{"name": "anyrig-viewer-deps", "private": true}' > package.json
npm install --no-audit --no-fund --loglevel=error --save-exact \
  "three@$THREE_VERSION" "esbuild@$ESBUILD_VERSION" > /dev/null
# Only what render/viewer.cc's player uses, so the bundle stays small (tree-shaken).
cat > anyrig-three-entry.js <<'JS'
import {
  AmbientLight, BufferAttribute, BufferGeometry, Color, DirectionalLight, DynamicDrawUsage,
  GridHelper, Group, InstancedMesh, LineBasicMaterial, LineSegments, Matrix4, Mesh,
  MeshBasicMaterial, MeshLambertMaterial, PerspectiveCamera, Scene, SphereGeometry, Vector3,
  WebGLRenderer, CircleGeometry, CylinderGeometry, Quaternion, Object3D,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
globalThis.THREE = {
  AmbientLight, BufferAttribute, BufferGeometry, Color, DirectionalLight, DynamicDrawUsage,
  GridHelper, Group, InstancedMesh, LineBasicMaterial, LineSegments, Matrix4, Mesh,
  MeshBasicMaterial, MeshLambertMaterial, PerspectiveCamera, Scene, SphereGeometry, Vector3,
  WebGLRenderer, CircleGeometry, CylinderGeometry, Quaternion, Object3D, OrbitControls,
};
JS
./node_modules/.bin/esbuild anyrig-three-entry.js --bundle --format=iife --minify \
  --legal-comments=inline --log-level=warning --outfile=anyrig-three.js.tmp
mv anyrig-three.js.tmp anyrig-three.js
echo "$stamp" > .anyrig-stamp
echo "prepare-viewer: $(wc -c < anyrig-three.js) bytes in $bundle"

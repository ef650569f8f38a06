#!/usr/bin/env bash
# One command from a fresh Debian machine: install packages, build, run the main job on examples/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
bash scripts/demo.sh

#!/usr/bin/env bash
# The README's test command: installs dependencies, builds, prepares the dataset cache the
# data tests read, and runs the whole CTest suite.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
bash "$ROOT/scripts/install-deps.sh"
bash "$ROOT/scripts/build.sh"
if [ ! -f "$BUILD_DIR/dataset/READY" ]; then
  echo "test: building the training-set cache from ../shared/data (needed by data/eval tests)"
  "$BUILD_DIR/runtime/app/motion/motion" dataset build --out "$BUILD_DIR/dataset"
  touch "$BUILD_DIR/dataset/READY"
fi
cd "$BUILD_DIR"
ctest --output-on-failure --timeout 900 -j 2 "$@"

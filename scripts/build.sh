#!/usr/bin/env bash
# Configures and builds the project into build/ (or $BUILD_DIR). Idempotent and incremental.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
JOBS="${JOBS:-$(nproc)}"
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -G Ninja -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@"
fi
echo "build: compiling with $JOBS jobs into $BUILD_DIR (first build takes several minutes: LibTorch)"
cmake --build "$BUILD_DIR" -j "$JOBS"

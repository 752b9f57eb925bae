#!/usr/bin/env bash
# Configures and builds the project into build/ (or $BUILD_DIR). Idempotent and incremental.
# BUILD_TYPE=RelWithDebInfo for debug info (needs ~3 GB more disk).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
JOBS="${JOBS:-$(nproc)}"
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -G Ninja -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" "$@"
fi
echo "build: compiling with $JOBS jobs into $BUILD_DIR (first build takes several minutes: LibTorch)"
cmake --build "$BUILD_DIR" -j "$JOBS"

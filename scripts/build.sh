#!/usr/bin/env bash
# Configures and builds the project into build/ (or $BUILD_DIR). Idempotent and incremental.
# BUILD_TYPE=RelWithDebInfo for debug info (needs ~3 GB more disk); ANIM_WERROR=ON for -Werror.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
JOBS="${JOBS:-$(nproc)}"
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -G Ninja -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" "$@"
fi
# ANIM_WERROR=ON|OFF (environment): warnings as errors for our own code (CI sets ON).
if [ -n "${ANIM_WERROR:-}" ]; then
  cmake "$BUILD_DIR" -DANIM_WERROR="$ANIM_WERROR" >/dev/null
fi
echo "build: compiling with $JOBS jobs into $BUILD_DIR (first build takes several minutes: LibTorch)"
cmake --build "$BUILD_DIR" -j "$JOBS"

#!/usr/bin/env bash
# clang-tidy (the repository's .clang-tidy) over the project's own sources that do not include
# LibTorch, i.e. every file of compile_commands.json outside tests/ and bench/ whose compile
# command has no torch include path (the torch-linked files are left out: each takes minutes to
# parse). Usage: scripts/tidy.sh [BUILD_DIR] (default build/; needs a configured build, the
# generated headers are not needed). Fails when any check fires.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${1:-$ROOT/build}"
CLANG_TIDY="${CLANG_TIDY:-clang-tidy}"
mapfile -t files < <(python3 - "$BUILD_DIR/compile_commands.json" "$ROOT" <<'PY'
import json, os, sys
root = os.path.realpath(sys.argv[2]) + "/"
seen = set()
for c in json.load(open(sys.argv[1])):
    f = os.path.realpath(os.path.join(c["directory"], c["file"]))
    cmd = c.get("command") or " ".join(c.get("arguments", []))
    rel = f[len(root):] if f.startswith(root) else None
    if rel is None or rel.startswith(("tests/", "bench/")) or "torch" in cmd or rel in seen:
        continue
    seen.add(rel)
    print(rel)
PY
)
echo "tidy: ${#files[@]} files ($("$CLANG_TIDY" --version | grep -m1 version))"
cd "$ROOT"
# -Wshadow=local is GCC's spelling; clang only needs to ignore it.
printf '%s\0' "${files[@]}" |
  xargs -0 -n 1 -P "${TIDY_JOBS:-$(nproc)}" "$CLANG_TIDY" -p "$BUILD_DIR" --quiet --warnings-as-errors='*' \
        --extra-arg=-Wno-unknown-warning-option
echo "tidy: clean"

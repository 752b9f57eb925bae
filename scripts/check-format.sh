#!/usr/bin/env bash
# Fails (and names the places) when a tracked C++ file differs from what clang-format makes of
# it with the repository's .clang-format. Fix with: git ls-files -z '*.cpp' '*.hpp' '*.h' '*.cc' |
# xargs -0 clang-format -i
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
CLANG_FORMAT="${CLANG_FORMAT:-clang-format}"
git ls-files -z '*.cpp' '*.hpp' '*.h' '*.cc' | xargs -0 -r "$CLANG_FORMAT" --dry-run -Werror
echo "check-format: $(git ls-files '*.cpp' '*.hpp' '*.h' '*.cc' | wc -l) files clean ($("$CLANG_FORMAT" --version | head -n 1))"

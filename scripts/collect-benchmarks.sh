#!/usr/bin/env bash
# Rebuilds BENCHMARKS.md from the per-area result files in bench/results/ (each written by the
# benchmark's owner with the exact command, machine and conditions of its figures).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$ROOT/BENCHMARKS.md"
{
  cat "$ROOT/bench/SUMMARY.md"
  for area in data model train stream safety retarget can integration eval viewer; do
    f="$ROOT/bench/results/$area.md"
    [ -f "$f" ] || continue
    echo
    echo "---"
    echo
    # Demote headings one level so each area is a section of this file.
    sed 's/^#/##/' "$f"
  done
} > "$out"
echo "wrote $out"

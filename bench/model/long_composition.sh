#!/usr/bin/env bash
# Offline generation of one long composition (32 segments, ~132 s of motion, 3,948 frames) with
# the fast sampler: the size of one protocol composition in `motion eval`, where attention cost
# and memory grow with the length. Prints the CLI's own timing line and the peak RSS.
# Usage: bench/model/long_composition.sh [BUILD_DIR] [MODEL_DIR] [STEPS]
set -euo pipefail
build=${1:-build}
model=${2:-models/default}
steps=${3:-10}
segments=(
  "wave right hand:4.2" "run:2.4" "raise both hands:5.3" "raise both hands:4.6" "bow:1.5"
  "walk:6.0" "turn left:3.4" "walk:4.9" "kick:5.0" "bow:4.3" "run:6.0" "walk:1.1" "walk:6.3"
  "turn left:4.8" "turn left:5.1" "bow:5.3" "raise both hands:4.1" "punch:2.3" "bow:5.3"
  "kick:6.2" "turn left:5.7" "run:2.0" "kick:1.7" "punch:6.0" "turn left:3.8" "bow:2.7"
  "raise both hands:5.7" "turn left:4.3" "walk:3.7" "turn left:3.3" "wave right hand:3.1"
  "punch:1.5"
)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1 /usr/bin/time -f "peak RSS %M KB, wall %e s" \
  "$build/runtime/app/motion/motion" generate "${segments[@]}" --model "$model" --steps "$steps" \
  --threads 1 --seed 2 --joints "$out/long.npy" 2>&1 | grep -E "generated|peak RSS"

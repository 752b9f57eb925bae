#!/usr/bin/env bash
# Jerk of each features -> joints decode on the issue's composition (seeds 1..N, jump guard off)
# against the real clips; the table of bench/results/decode.md.
#
# Usage: bench/model/decode_jerk.sh BUILD_DIR DECODE_BENCH [MODEL_DIR] [SEEDS] [WORK_DIR]
#   BUILD_DIR has runtime/app/motion/motion and the dataset cache; DECODE_BENCH is
#   bench/model/decode_bench of any build (it is torch-free). Feature files in WORK_DIR are reused.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "$1")"
BENCH="$(realpath -m "$2")"
MODEL="$(realpath -m "${3:-$ROOT/models/default}")"
SEEDS="${4:-16}"
WORK="${5:-$(mktemp -d /tmp/decode-jerk.XXXXXX)}"
mkdir -p "$WORK"
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
files=()
for s in $(seq 1 "$SEEDS"); do
  f="$WORK/composition_s$s.npy"
  [[ -f "$f" ]] || "$BUILD_DIR/runtime/app/motion/motion" generate "walk:3" "wave right hand:3" \
    "bow:3" "run:3" --seed "$s" --jump-guard 0 --model "$MODEL" --features "$f" >/dev/null
  files+=("$f")
done
echo "model $MODEL, composition walk/wave right hand/bow/run 3 s each, seeds 1-$SEEDS, guard off"
"$BENCH" --dataset "$BUILD_DIR/dataset" --weights 1,2,4,8,16 --jump-guard 12,0.2 \
  --stream-sim 30,60,30 "${files[@]}"

#!/usr/bin/env bash
# Trainer throughput, side by side in one run on this machine: training frames/s (valid frames,
# padding not counted) of the same recipe under each trainer setting, each for STEPS steps of
# `motion train --max-steps`, the trainer's own "mean training frames/s" line.
#   A  today's trainer: config/train/default.toml as is (per-crop lengths, threads = 2)
#   B  one crop length per batch ([train] crop_length = "batch"), threads = 2
#   C  B on one thread (what the long run uses while the other core works)
#   D  B as two data-parallel ranks of one thread each (c10d/Gloo on loopback, `--world-size 2`):
#      batch_size per rank, so a step is twice the batch
#   E  D with half the batch per rank: the same 32-clip step as A-C, split over two processes
# Usage: bench/model/train_throughput.sh [BUILD_DIR] [STEPS] [CONFIG]
#   defaults: build, 40, config/train/default.toml. Needs the dataset cache (scripts/test.sh).
#   Run it on an otherwise idle machine: both cores are the trainer's in A and B.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "${1:-$ROOT/build}")"
STEPS="${2:-40}"
CONFIG="$(realpath -m "${3:-$ROOT/config/train/default.toml}")"
MOTION="$BUILD_DIR/runtime/app/motion/motion"
[[ -x "$MOTION" ]] || { echo "train_throughput: $MOTION not built" >&2; exit 1; }
[[ -f "$BUILD_DIR/dataset/READY" ]] || { echo "train_throughput: no dataset cache" >&2; exit 1; }
WORK="$(mktemp -d /tmp/train-throughput.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
export OMP_WAIT_POLICY=PASSIVE

BATCH=$(sed -n 's/^batch_size *= *\([0-9]*\).*/\1/p' "$CONFIG" | head -n 1)
PORT=$((29600 + RANDOM % 300))

# variant NAME THREADS CROP_LENGTH [RANKS [BATCH_PER_RANK]]
variant() {
  local name="$1" threads="$2" crop="$3" ranks="${4:-1}" batch="${5:-$BATCH}" cfg="$WORK/$1.toml"
  sed -e "s/^threads *=.*/threads = $threads/" -e '/^crop_length *=/d' \
      -e "s/^\[train\]/[train]\ncrop_length = \"$crop\"/" \
      -e "s/^batch_size *=.*/batch_size = $batch/" \
      -e 's/^checkpoint_minutes *=.*/checkpoint_minutes = 0/' \
      -e 's/^val_every *=.*/val_every = 0/' "$CONFIG" > "$cfg"
  local log="$WORK/$name.log" t0 t1 r
  t0=$(date +%s.%N)
  if [[ "$ranks" -gt 1 ]]; then
    PORT=$((PORT + 1))
    for ((r = 1; r < ranks; r++)); do
      OPENBLAS_NUM_THREADS="$threads" "$MOTION" train --config "$cfg" --data "$BUILD_DIR/dataset" \
          --max-steps "$STEPS" --world-size "$ranks" --rank "$r" --store "127.0.0.1:$PORT" \
          > "$log.rank$r" 2>&1 &
    done
    OPENBLAS_NUM_THREADS="$threads" "$MOTION" train --config "$cfg" --data "$BUILD_DIR/dataset" \
        --out "$WORK/$name" --max-steps "$STEPS" --world-size "$ranks" --rank 0 \
        --store "127.0.0.1:$PORT" > "$log" 2>&1 ||
      { echo "train_throughput: variant $name failed:" >&2; tail -n 5 "$log" >&2; exit 1; }
    wait
  else
    OPENBLAS_NUM_THREADS="$threads" "$MOTION" train --config "$cfg" --data "$BUILD_DIR/dataset" \
        --out "$WORK/$name" --max-steps "$STEPS" > "$log" 2>&1 ||
      { echo "train_throughput: variant $name failed:" >&2; tail -n 5 "$log" >&2; exit 1; }
  fi
  t1=$(date +%s.%N)
  local fps
  # The summary prints e.g. 4.37e+03: awk turns it into a plain number.
  fps=$(sed -n 's/.*mean training frames\/s \([0-9.e+]*\).*/\1/p' "$log" | tail -n 1 |
        awk '{printf "%.0f", $1}')
  printf '%-64s %10s %8.0f s\n' "$name (threads $threads, crop $crop, ranks $ranks, batch $batch)" "$fps" \
         "$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')"
  echo "$fps" > "$WORK/$name.fps"
}
echo "train_throughput: $STEPS steps each of $(basename "$CONFIG") on $(nproc) cores, $(date -u +%FT%TZ)"
printf '%-64s %10s %10s\n' "variant" "frames/s" "wall"
variant A-today 2 clip
variant B-batch-length 2 batch
variant C-batch-length-1-thread 1 batch
variant D-2-ranks-1-thread 1 batch 2
variant E-2-ranks-half-batch 1 batch 2 $((BATCH / 2))
a=$(cat "$WORK/A-today.fps")
for v in B-batch-length C-batch-length-1-thread D-2-ranks-1-thread E-2-ranks-half-batch; do
  awk -v v="$v" -v b="$(cat "$WORK/$v.fps")" -v a="$a" 'BEGIN {printf "%s vs A: %.2fx\n", v, b / a}'
done

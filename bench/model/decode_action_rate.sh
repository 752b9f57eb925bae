#!/usr/bin/env bash
# Does a smoother decode keep the action? Single-action features (seeds 1..N, jump guard off, as
# decode_bench measures them) decoded each way (bench/model/decode_bench --out) and scored by
# action_check.py against every real clip of the label, as action_rate.sh does for the ric path.
#
# Usage: bench/model/decode_action_rate.sh BUILD_DIR DECODE_BENCH [MODEL_DIR] [SEEDS] [WORK_DIR]
#        [DECODES]   DECODES: space-separated, "fused:W" for a velocity weight (default
#        "ric fk fused:4 fused:16"). Feature files already in WORK_DIR are reused.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "$1")"
BENCH="$(realpath -m "$2")"
MODEL="$(realpath -m "${3:-$ROOT/models/default}")"
SEEDS="${4:-8}"
WORK="${5:-$(mktemp -d /tmp/decode-action.XXXXXX)}"
DECODES="${6:-ric fk fused:4 fused:16}"
MOTION="$BUILD_DIR/runtime/app/motion/motion"
DATA="$BUILD_DIR/dataset"
PY=/usr/bin/python3
mkdir -p "$WORK"
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
echo "model $MODEL, $SEEDS seeds, 3 s per action, jump guard off, decodes: $DECODES"
for a in "walk" "wave right hand" "bow" "run" "wave left hand" "raise both hands" "kick" "punch" \
  "turn left" "turn right"; do
  tag=${a// /_}
  b=$("$ROOT/bench/model/real_clips.sh" "$MOTION" "$DATA" "$a" "$WORK/real_$tag.npy") || continue
  for s in $(seq 1 "$SEEDS"); do
    f="$WORK/feat_${tag}_$s.npy"
    [[ -f "$f" ]] || "$MOTION" generate "$a:3" --model "$MODEL" --seed "$s" --threads 1 \
      --jump-guard 0 --features "$f" >/dev/null
  done
  for d in $DECODES; do
    method=${d%%:*}
    weight=${d#*:}
    [[ "$weight" == "$d" ]] && weight=4
    gen=()
    for s in $(seq 1 "$SEEDS"); do
      j="$WORK/joints_${tag}_${d/:/_}_$s.npy"
      "$BENCH" --decode "$method" --weight "$weight" --out "$j" "$WORK/feat_${tag}_$s.npy"
      gen+=("$j")
    done
    echo "decode $d:"
    "$PY" "$ROOT/bench/model/action_check.py" --action "$a" --real "$WORK/real_$tag.npy" \
      --boundaries "$b" "${gen[@]}"
  done
done

#!/usr/bin/env bash
# How often does a model show the action it was asked for? For each action, N single-action
# generations ("ACTION:SECONDS", seeds 1..N, the bundle's sampler defaults) are measured against
# every real clip of that label in the dataset cache (bench/model/action_check.py says what is
# measured per action and when a clip counts as showing it).
#
# Usage: bench/model/action_rate.sh [BUILD_DIR] [MODEL_DIR] [SEEDS] [SECONDS] [ACTIONS] [FIRST_SEED]
#        [-- extra motion generate options, e.g. --pe rpe or --attention-window 0]
#   defaults: build, models/default, 8, 3, the brief's actions and the other labelled ones
#   (ACTIONS is a '|'-separated list), 1. Seeds FIRST_SEED.. FIRST_SEED+SEEDS-1: choose a model
#   on one set of seeds and report it on another. Needs the dataset cache (scripts/test.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "${1:-$ROOT/build}")"
MODEL="$(realpath -m "${2:-$ROOT/models/default}")"
SEEDS="${3:-8}"
SECONDS_PER="${4:-3}"
ACTIONS="${5:-walk|wave right hand|bow|run|wave left hand|raise both hands|kick|punch|turn left|turn right}"
FIRST_SEED="${6:-1}"
shift $(( $# < 6 ? $# : 6 ))
[[ "${1:-}" == "--" ]] && shift
EXTRA=("$@")
MOTION="$BUILD_DIR/runtime/app/motion/motion"
DATA="$BUILD_DIR/dataset"
PY=/usr/bin/python3
[[ -x "$MOTION" ]] || { echo "action_rate: $MOTION not built" >&2; exit 1; }
[[ -f "$DATA/READY" ]] || { echo "action_rate: no dataset cache in $DATA" >&2; exit 1; }
WORK="$(mktemp -d /tmp/action-rate.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
echo "model $MODEL, $SEEDS seeds from $FIRST_SEED, $SECONDS_PER s per action, options: ${EXTRA[*]:-none}"
IFS='|' read -r -a acts <<<"$ACTIONS"
for a in "${acts[@]}"; do
  tag=${a// /_}
  b=$("$ROOT/bench/model/real_clips.sh" "$MOTION" "$DATA" "$a" "$WORK/real_$tag.npy") || continue
  gen=()
  for s in $(seq "$FIRST_SEED" $((FIRST_SEED + SEEDS - 1))); do
    f="$WORK/${tag}_$s.npy"
    "$MOTION" generate "$a:$SECONDS_PER" --model "$MODEL" --seed "$s" --threads 1 \
      "${EXTRA[@]}" --joints "$f" >/dev/null
    gen+=("$f")
  done
  "$PY" "$ROOT/bench/model/action_check.py" --action "$a" --real "$WORK/real_$tag.npy" \
    --boundaries "$b" "${gen[@]}"
done

#!/usr/bin/env bash
# How often does a model show the action it was asked for? For each action, N single-action
# generations ("ACTION:SECONDS", seeds 1..N, the bundle's sampler defaults) are measured against
# every real clip of that label in the dataset cache (bench/model/action_check.py says what is
# measured per action and when a clip counts as showing it).
#
# Usage: bench/model/action_rate.sh [BUILD_DIR] [MODEL_DIR] [SEEDS] [SECONDS] [ACTIONS] [FIRST_SEED]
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
MOTION="$BUILD_DIR/runtime/app/motion/motion"
DATA="$BUILD_DIR/dataset"
PY=/usr/bin/python3
[[ -x "$MOTION" ]] || { echo "action_rate: $MOTION not built" >&2; exit 1; }
[[ -f "$DATA/READY" ]] || { echo "action_rate: no dataset cache in $DATA" >&2; exit 1; }
WORK="$(mktemp -d /tmp/action-rate.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
echo "model $MODEL, $SEEDS seeds from $FIRST_SEED, $SECONDS_PER s per action"
IFS='|' read -r -a acts <<<"$ACTIONS"
for a in "${acts[@]}"; do
  tag=${a// /_}
  # Every clip of the label (all splits): the reference range of the measure.
  clips=$(awk -F'\t' -v c="$a" 'NR > 1 && $2 == c { print $1 }' "$DATA/clips.tsv" | sort -u |
          paste -sd, -)
  if [[ -z "$clips" ]]; then echo "action_rate: no real clips labelled '$a'" >&2; continue; fi
  b=$("$MOTION" eval export-clips --dataset "$DATA" --clips "$clips" --out "$WORK/real_$tag.npy" |
      sed -n 's/^--boundaries \([0-9,]*\).*/\1/p')
  gen=()
  for s in $(seq "$FIRST_SEED" $((FIRST_SEED + SEEDS - 1))); do
    f="$WORK/${tag}_$s.npy"
    "$MOTION" generate "$a:$SECONDS_PER" --model "$MODEL" --seed "$s" --threads 1 \
      --joints "$f" >/dev/null
    gen+=("$f")
  done
  "$PY" "$ROOT/bench/model/action_check.py" --action "$a" --real "$WORK/real_$tag.npy" \
    --boundaries "$b" "${gen[@]}"
done

#!/usr/bin/env bash
# The brief's composition, "walk:4" "wave right hand:3" "bow:2" (motion generate, BPE, the
# bundle's sampler defaults), for N seeds: each segment is measured as in action_rate.sh
# against the real clips of its label. Actions that show alone can fade in a composition,
# where the RPE steps let each segment attend to its neighbours.
# Also prints the boundary PJ (mean and max over the seeds) and the one-frame joint steps.
#
# Usage: bench/model/composition_rate.sh [BUILD_DIR] [MODEL_DIR] [SEEDS] [FIRST_SEED] [-- extra
#        motion generate options, e.g. --pe ape]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "${1:-$ROOT/build}")"
MODEL="$(realpath -m "${2:-$ROOT/models/default}")"
SEEDS="${3:-8}"
FIRST_SEED="${4:-1}"
shift $(( $# < 4 ? $# : 4 ))
[[ "${1:-}" == "--" ]] && shift
EXTRA=("$@")
MOTION="$BUILD_DIR/runtime/app/motion/motion"
DATA="$BUILD_DIR/dataset"
[[ -x "$MOTION" ]] || { echo "composition_rate: $MOTION not built" >&2; exit 1; }
[[ -f "$DATA/READY" ]] || { echo "composition_rate: no dataset cache in $DATA" >&2; exit 1; }
WORK="$(mktemp -d /tmp/composition-rate.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
echo "model $MODEL, seeds $FIRST_SEED..$((FIRST_SEED + SEEDS - 1)), options: ${EXTRA[*]:-none}"
gen=()
for s in $(seq "$FIRST_SEED" $((FIRST_SEED + SEEDS - 1))); do
  "$MOTION" generate "walk:4" "wave right hand:3" "bow:2" --model "$MODEL" --seed "$s" \
    --threads 1 "${EXTRA[@]}" --joints "$WORK/comp_$s.npy" >/dev/null
  gen+=("$WORK/comp_$s.npy")
done
# Segment frames at 30 fps: walk 0-120, wave 120-210, bow 210-270.
for seg in "walk:0:120" "wave right hand:120:210" "bow:210:270"; do
  a=${seg%%:*}; range=${seg#*:}
  b=$("$ROOT/bench/model/real_clips.sh" "$MOTION" "$DATA" "$a" "$WORK/real.npy")
  /usr/bin/python3 "$ROOT/bench/model/action_check.py" --action "$a" --real "$WORK/real.npy" \
    --boundaries "$b" --frames "$range" "${gen[@]}"
done
# Transition smoothness of the same generations: PJ at the two boundaries (motion eval jerk,
# the reference's metric), mean and max over the seeds.
for f in "${gen[@]}"; do
  "$MOTION" eval jerk "$f" --boundaries 120,210 | awk '$1 == "PJ" { print $2 }'
done | awk '{ s += $1; if ($1 > m) m = $1; n++ }
  END { if (n) printf "boundary PJ (m/frame^3) over %d seeds: mean %.3f  max %.3f\n", n, s / n, m }'
# One-frame steps (docs/model.md "Jump guard"): no real clip moves a joint more than 0.343 m
# between two frames.
/usr/bin/python3 - "${gen[@]}" <<'PY'
import sys
import numpy as np
n, top = 0, 0.0
for f in sys.argv[1:]:
    j = np.load(f)
    step = np.linalg.norm(j[1:] - j[:-1], axis=2).max(axis=1)
    n += bool((step > 0.4).any())
    top = max(top, float(step.max()))
print("compositions with a joint step > 0.4 m/frame: %d of %d, largest step %.2f m"
      % (n, len(sys.argv) - 1, top))
PY

#!/usr/bin/env bash
# One-frame joint steps in what motiond streams: runs the daemon with MODEL_DIR on the command
# sequence of scripts/demo.sh, records 40 s with motionctl and prints the largest joint step
# between two frames (no real clip exceeds 0.343 m; docs/model.md "Jump guard").
# Usage: bench/stream/jump_steps.sh [BUILD_DIR] [MODEL_DIR] [GUARD] [OUT_PREFIX] [DECODE]
#   GUARD: motiond's [model] jump_guard_speed in m/s (0 = off; default -1 = the bundle's)
#   DECODE: motiond's [model] decode, ric | fk | fused (default: the bundle's)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "${1:-$ROOT/build}")"
MODEL="$(realpath -m "${2:-$ROOT/models/default}")"
GUARD="${3:--1}"
OUT="${4:-/tmp/jump-steps}"
DECODE="${5:-}"
CMD_EP=tcp://127.0.0.1:5570 STREAM_EP=tcp://127.0.0.1:5571
MOTIOND="$BUILD_DIR/runtime/app/motiond/motiond"
CTL=("$BUILD_DIR/runtime/app/motionctl/motionctl" --command "$CMD_EP" --stream "$STREAM_EP"
     --timeout-ms 3000)
[[ -x "$MOTIOND" && -x "${CTL[0]}" ]] || { echo "jump_steps: build motiond and motionctl" >&2; exit 1; }
sed -e "s|^bundle = \"models/default\"|bundle = \"$MODEL\"|" \
    -e "s|^jump_guard_speed = -1.0|jump_guard_speed = $GUARD|" \
    -e "s|^decode = \"\"|decode = \"$DECODE\"|" "$ROOT/config/motiond.toml" > "$OUT.toml"
grep -q "^jump_guard_speed = $GUARD" "$OUT.toml" || { echo "jump_steps: config/motiond.toml changed" >&2; exit 1; }
"$MOTIOND" --config "$OUT.toml" --command "$CMD_EP" --stream "$STREAM_EP" 2>"$OUT.log" &
daemon=$!
trap 'kill "$daemon" 2>/dev/null || true' EXIT
for _ in $(seq 120); do "${CTL[@]}" status >/dev/null 2>&1 && break; sleep 0.5; done
"${CTL[@]}" record "$OUT" --seconds 40 >/dev/null &
rec=$!
sleep 1
say() { "${CTL[@]}" "$@" >/dev/null 2>&1 || true; }
say say "walk forward" --seconds 4; say queue "wave right hand" --seconds 3; sleep 4
say say "run" --seconds 3; sleep 3.5
say say "turn left" --seconds 4; say queue "bow" --seconds 3; sleep 5
say say "dance happily" --seconds 5; sleep 5.5
say say "walk backward" --seconds 3; say queue "raise both hands" --seconds 3; sleep 6
say stop; sleep 3
wait "$rec" || true
"${CTL[@]}" shutdown >/dev/null 2>&1 || true
/usr/bin/python3 - "$OUT.npy" "$MODEL" "$GUARD" "$DECODE" <<'PY'
import sys
import numpy as np
j = np.load(sys.argv[1])
step = np.linalg.norm(j[1:] - j[:-1], axis=2).max(axis=1)
jerk = np.abs(j[3:] - 3 * j[2:-1] + 3 * j[1:-2] - j[:-3]).sum(axis=2).max(axis=1)
print("%s, guard %s, decode %s: %d frames, largest joint step %.3f m, frames with a step > 0.4 m:"
      " %d, mean jerk %.4f m/frame^3 (real clips 0.0165)"
      % (sys.argv[2], sys.argv[3], sys.argv[4] or "bundle's", len(j), step.max(),
         int((step > 0.4).sum()), jerk.mean()))
PY

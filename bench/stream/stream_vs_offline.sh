#!/usr/bin/env bash
# Stream quality against offline generation (issue: "transition PJ and AUJ within 1.5x of
# offline BPE generation of the same segments with the same model").
#
# For each seed: motiond plays a scripted sequence of queued segments (the boundaries are
# known in advance, as offline) and `motionctl record` captures the model-rate stream; then
# `motion generate` produces the same segments offline with BPE. Both are scored by
# `motion eval jerk` at the boundaries between the scripted segments only (the idle lead-in
# and lead-out of the recording are left out). A second run per seed sends the same texts as
# `say now` interrupts at the same times, which is the live-use case.
#
# Usage: bench/stream/stream_vs_offline.sh [BUILD_DIR] [MODEL_DIR] [SEEDS]
#   defaults: build, models/default, "1 2 3"; writes bench/results/stream_quality.tsv
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="$(realpath -m "${1:-$ROOT/build}")"
MODEL="$(realpath -m "${2:-$ROOT/models/default}")"
SEEDS="${3:-1 2 3}"
MOTIOND="$BUILD_DIR/runtime/app/motiond/motiond"
MOTION="$BUILD_DIR/runtime/app/motion/motion"
CTL_BIN="$BUILD_DIR/runtime/app/motionctl/motionctl"
for b in "$MOTIOND" "$MOTION" "$CTL_BIN"; do
  [[ -x "$b" ]] || { echo "stream_vs_offline: $b not built" >&2; exit 1; }
done
PY=/usr/bin/python3
WORK="$(mktemp -d /tmp/stream-vs-offline.XXXXXX)"
CMD_EP="ipc://$WORK/cmd"
STREAM_EP="ipc://$WORK/stream"
CTL=("$CTL_BIN" --command "$CMD_EP" --stream "$STREAM_EP" --timeout-ms 5000)
OUT_TSV="$ROOT/bench/results/stream_quality.tsv"

# text:seconds; every segment is a different action so each boundary is a real transition.
SEGMENTS=("walk:3" "bow:3" "run:3" "say bye with one hand:3" "kick:3" "walk backward:3"
          "punch:3" "turn left:3")
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1

DAEMON_PID=""
cleanup() {
  if [[ -n "$DAEMON_PID" ]] && kill -0 "$DAEMON_PID" 2>/dev/null; then
    kill -TERM "$DAEMON_PID" 2>/dev/null || true
    wait "$DAEMON_PID" 2>/dev/null || true
  fi
}
trap cleanup EXIT INT TERM

start_daemon() {  # $1 = seed
  sed "s/^seed = .*/seed = $1/" "$ROOT/config/motiond.toml" >"$WORK/motiond.toml"
  "$MOTIOND" --config "$WORK/motiond.toml" --bundle "$MODEL" --command "$CMD_EP" \
    --stream "$STREAM_EP" 2>"$WORK/motiond.log" &
  DAEMON_PID=$!
  for _ in $(seq 240); do
    "${CTL[@]}" status >/dev/null 2>&1 && return 0
    kill -0 "$DAEMON_PID" 2>/dev/null || { cat "$WORK/motiond.log" >&2; exit 1; }
    sleep 0.5
  done
  echo "stream_vs_offline: motiond not ready" >&2
  exit 1
}
stop_daemon() {
  "${CTL[@]}" shutdown >/dev/null 2>&1 || kill -TERM "$DAEMON_PID"
  wait "$DAEMON_PID" 2>/dev/null || true
  DAEMON_PID=""
}

# Boundaries between the scripted segments, from the recording's segment list.
stream_boundaries() {  # $1 = recording json
  "$PY" - "$1" "${SEGMENTS[@]}" <<'EOF'
import json, sys
rec = json.load(open(sys.argv[1]))
texts = [s.rsplit(":", 1)[0] for s in sys.argv[2:]]
segs = rec["segments"]
# the scripted segments are the run of segments whose texts match the script in order
starts = []
for i in range(len(segs) - len(texts) + 1):
    if [s["text"] for s in segs[i:i + len(texts)]] == texts:
        starts = [int(s["start"]) for s in segs[i + 1:i + len(texts)]]
        break
if not starts:
    sys.exit("recording does not contain the scripted sequence: %s" % [s["text"] for s in segs])
print(",".join(str(s) for s in starts))
EOF
}

# PJ and AUJ from `motion eval jerk` output.
score() {  # $1 = joints.npy, $2 = boundaries
  "$MOTION" eval jerk "$1" --boundaries "$2" | awk '/^PJ/ {pj=$2} /^AUJ/ {auj=$2} END {print pj, auj}'
}

total_s=0
for s in "${SEGMENTS[@]}"; do total_s=$((total_s + ${s##*:})); done
printf "seed\tmode\tPJ\tAUJ\n" >"$OUT_TSV.tmp"
for seed in $SEEDS; do
  for mode in queue now; do
    echo "== seed $seed, stream ($mode)"
    start_daemon "$seed"
    "${CTL[@]}" record "$WORK/rec_$mode" --seconds $((total_s + 4)) >/dev/null &
    rec=$!
    sleep 1
    first=1
    for s in "${SEGMENTS[@]}"; do
      text="${s%:*}" secs="${s##*:}"
      if [[ $mode == queue ]]; then
        if [[ $first == 1 ]]; then "${CTL[@]}" say "$text" --seconds "$secs" >/dev/null
        else "${CTL[@]}" queue "$text" --seconds "$secs" >/dev/null; fi
      else
        # until replaced, so no idle gap appears between the interrupts; the last one ends
        if [[ "$s" == "${SEGMENTS[-1]}" ]]; then "${CTL[@]}" say "$text" --seconds "$secs" >/dev/null
        else "${CTL[@]}" say "$text" >/dev/null; fi
        sleep "$secs"
      fi
      first=0
    done
    wait "$rec"
    stop_daemon
    b=$(stream_boundaries "$WORK/rec_$mode.json")
    read -r pj auj < <(score "$WORK/rec_$mode.npy" "$b")
    echo "   boundaries $b -> PJ $pj AUJ $auj"
    printf "%s\tstream-%s\t%s\t%s\n" "$seed" "$mode" "$pj" "$auj" >>"$OUT_TSV.tmp"
  done
  echo "== seed $seed, offline BPE"
  "$MOTION" generate "${SEGMENTS[@]}" --model "$MODEL" --seed "$seed" --pe bpe \
    --joints "$WORK/off.npy" >"$WORK/gen.log"
  b="" acc=0
  for s in "${SEGMENTS[@]:0:${#SEGMENTS[@]}-1}"; do
    acc=$((acc + ${s##*:} * 30)); b+="${b:+,}$acc"
  done
  read -r pj auj < <(score "$WORK/off.npy" "$b")
  echo "   boundaries $b -> PJ $pj AUJ $auj"
  printf "%s\toffline-bpe\t%s\t%s\n" "$seed" "$pj" "$auj" >>"$OUT_TSV.tmp"
done
mv "$OUT_TSV.tmp" "$OUT_TSV"
echo "== summary (mean over seeds) -> $OUT_TSV"
awk -F'\t' 'NR > 1 {n[$2]++; pj[$2] += $3; auj[$2] += $4}
  END {for (m in n) printf "%-14s PJ %.4f  AUJ %.4f  (n=%d)\n", m, pj[m] / n[m], auj[m] / n[m], n[m]}' \
  "$OUT_TSV" | sort
rm -rf "$WORK"

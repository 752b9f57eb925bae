#!/bin/bash
# End-to-end robot path: motiond --fake -> retarget (default humanoid) -> safety -> CAN sink ->
# simulated bus -> simmotors, recorded to a candump log; SIGTERM must exit 0; the log must parse
# (ours and can-utils' log2asc), respect the safety limits, and replay through `motion replay`
# (safety again) onto fresh simulated motors.
# usage: run_robot_e2e.sh BUILD_DIR SOURCE_DIR [SECONDS]   (env MOTION: another `motion` binary,
# SIMMOTORS / MOTIONCTL likewise; KEEP=1 keeps the temp dir)
set -u
BIN=$1
SRC=$2
RUN_S=${3:-10}
TMP=$(mktemp -d /tmp/anim-e2e.XXXXXX)
TAG=e2e-$$-$RANDOM
BUS=sim:$TAG
BUS2=sim:$TAG-replay
CAN=$SRC/config/robots/default_humanoid_can.toml
RETARGET=$SRC/config/robots/default_humanoid.toml
URDF=$SRC/config/robots/default_humanoid.urdf
SAFETY=$SRC/config/safety/default.toml
RATE=50
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -KILL "$p" 2>/dev/null; done
  [ -n "${KEEP:-}" ] || rm -rf "$TMP"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$TMP"/*.err; do echo "--- $f"; tail -20 "$f"; done; exit 1; }
# wait_pid PID SECONDS -> exit code (124 on timeout)
wait_pid() {
  for _ in $(seq $(($2 * 20))); do
    if ! kill -0 "$1" 2>/dev/null; then wait "$1"; return $?; fi
    sleep 0.05
  done
  return 124
}

# The fake generator's stick figure has no toes: derive a mapping without the foot-pitch
# orientation tasks (the real model's 21-joint skeleton uses the shipped file unchanged).
/usr/bin/python3 - "$RETARGET" "$TMP/retarget.toml" "$URDF" <<'PY' || fail "cannot derive the retarget config"
import re, sys
chunks = open(sys.argv[1]).read().split("[[task]]")
out = [chunks[0].replace('urdf = "default_humanoid.urdf"', 'urdf = "%s"' % sys.argv[3])]
for c in chunks[1:]:
    if "Toes_" in c:
        c = re.sub(r"orientation_weight.*\n", "", c.split("[task.orientation]")[0])
    out.append(c)
open(sys.argv[2], "w").write("[[task]]".join(out))
PY
RETARGET=$TMP/retarget.toml

cat > "$TMP/motiond.toml" <<EOF
[publish]
rate_hz = $RATE
realtime = false
[zmq]
command = "ipc://$TMP/cmd"
stream = "ipc://$TMP/pose"
[robot]
retarget = "$RETARGET"
urdf = "$URDF"
[safety]
config = "$SAFETY"
estop = "fake"
[can]
enabled = true
robot = "$CAN"
bus = "$BUS"
record = "$TMP/robot.log"
EOF

"${SIMMOTORS:-$BIN/runtime/app/simmotors/simmotors}" --config "$CAN" --bus "$BUS" --summary "$TMP/sim1.txt" \
  > "$TMP/sim1.out" 2> "$TMP/sim1.err" &
SIM1=$!; PIDS+=($SIM1)
sleep 0.5
"$BIN/runtime/app/motiond/motiond" --config "$TMP/motiond.toml" --fake > "$TMP/motiond.out" 2> "$TMP/motiond.err" &
MD=$!; PIDS+=($MD)
CTL=("${MOTIONCTL:-$BIN/runtime/app/motionctl/motionctl}" --command "ipc://$TMP/cmd" --stream "ipc://$TMP/pose")
up=0
for _ in $(seq 100); do
  if "${CTL[@]}" --timeout-ms 300 status > /dev/null 2>&1; then up=1; break; fi
  kill -0 $MD 2>/dev/null || fail "motiond exited at start-up"
  sleep 0.1
done
[ $up = 1 ] || fail "motiond did not answer status"
step=$((RUN_S / 4 > 0 ? RUN_S / 4 : 1))
for text in "walk forward" "wave right hand" "turn left" "bow"; do
  "${CTL[@]}" say "$text" > /dev/null || fail "say \"$text\" refused"
  sleep $step
done
"${CTL[@]}" --json status > "$TMP/status.json" 2>&1 || fail "status failed"
grep -q '"motors_enabled": *true' "$TMP/status.json" || fail "motors not enabled: $(cat "$TMP/status.json")"
kill -TERM $MD
wait_pid $MD 15; rc=$?
[ $rc = 0 ] || fail "motiond exit code $rc after SIGTERM (expected 0)"
sleep 0.3
kill -TERM $SIM1
wait_pid $SIM1 5 || fail "simmotors did not exit"
cat "$TMP/sim1.txt"

[ -s "$TMP/robot.log" ] || fail "no candump log written"
IFACE=$(awk '/^\(/ {print $2; exit}' "$TMP/robot.log")
log2asc -I "$TMP/robot.log" -O "$TMP/robot.asc" "$IFACE" || fail "log2asc rejected the log"
[ -s "$TMP/robot.asc" ] || fail "log2asc wrote nothing"
/usr/bin/python3 "$SRC/tests/integration/check_robot_log.py" "$TMP/robot.log" "$CAN" "$URDF" \
  "$SAFETY" $RATE "$TMP/sim1.txt" || fail "robot log check"

"${SIMMOTORS:-$BIN/runtime/app/simmotors/simmotors}" --config "$CAN" --bus "$BUS2" --summary "$TMP/sim2.txt" \
  > "$TMP/sim2.out" 2> "$TMP/sim2.err" &
SIM2=$!; PIDS+=($SIM2)
sleep 0.5
"${MOTION:-$BIN/runtime/app/motion/motion}" replay "$TMP/robot.log" --to "$BUS2" --robot "$CAN" \
  --safety "$SAFETY" --urdf "$URDF" > "$TMP/replay.out" 2> "$TMP/replay.err" || fail "motion replay failed"
cat "$TMP/replay.out"
sleep 0.3
kill -TERM $SIM2
wait_pid $SIM2 5 || fail "replay simmotors did not exit"
cat "$TMP/sim2.txt"

grep -q "simmotors: summary" "$TMP/sim2.txt" || fail "no replay summary"
awk '/^simmotors:/ {for (i = 1; i <= NF; ++i) if ($i ~ /^commands=/) {split($i, a, "="); exit a[2] == 0}}' \
  "$TMP/sim2.txt" || fail "replay delivered no commands"
echo "PASS"

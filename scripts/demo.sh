#!/usr/bin/env bash
# The streaming demo: build motiond + motionctl, start the daemon on the default model
# (models/default), drive it with a scripted sequence of commands for ~40 s while recording
# the stream, then print the daemon's status and a summary of the recording.
#
#   scripts/demo.sh                # build dir: build/ (override with BUILD_DIR=...)
#   scripts/demo.sh --fake         # synthetic generator instead of the model (no bundle needed)
#   scripts/demo.sh --viewer       # also serve the viewer page (prints its URL; open it in a
#                                  # browser) and the Foxglove WebSocket on the same port
#   OUT=/tmp/demo scripts/demo.sh  # where the recording goes (OUT.npy + OUT.json)
#   SKIP_BUILD=1 scripts/demo.sh   # use the binaries already in BUILD_DIR
#
# The daemon is always stopped on exit (also on failure or Ctrl-C).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
OUT="${OUT:-/tmp/flowmotion-demo}"
CMD_EP="${CMD_EP:-tcp://127.0.0.1:5560}"
STREAM_EP="${STREAM_EP:-tcp://127.0.0.1:5561}"
MODEL_ARGS=()
VIEWER=0
for arg in "$@"; do
  case "$arg" in
    --fake) MODEL_ARGS=(--fake) ;;
    --viewer) VIEWER=1 ;;
    *) echo "demo: unknown argument $arg (use --fake, --viewer)" >&2; exit 2 ;;
  esac
done
if [[ ${#MODEL_ARGS[@]} -eq 0 && ! -f "$ROOT/models/default/bundle.toml" ]]; then
  echo "demo: models/default/bundle.toml not found; running the FAKE generator instead." >&2
  echo "      (train or fetch the default model first for real motion)" >&2
  MODEL_ARGS=(--fake)
fi

if [[ "${SKIP_BUILD:-0}" != 1 ]]; then
  if [[ "${SKIP_DEPS:-0}" != 1 ]]; then
    echo "== dependencies (Debian packages)"
    bash "$ROOT/scripts/install-deps.sh"
  fi
  echo "== build ($BUILD_DIR)"
  if [[ ! -f "$BUILD_DIR/build.ninja" ]]; then
    cmake -G Ninja -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" >/dev/null
  fi
  TARGETS=(motiond motionctl)
  # The page is built by the default target when node/npm exist; name it only then.
  if [[ $VIEWER == 1 ]] && ninja -C "$BUILD_DIR" -t targets all 2>/dev/null | grep -q '^viewer_web:'; then
    TARGETS+=(viewer_web)
  fi
  nice -n 10 ninja -C "$BUILD_DIR" "${TARGETS[@]}"
fi
VIEWER_ARGS=()
[[ $VIEWER == 1 ]] && VIEWER_ARGS=(--viewer)
MOTIOND="$BUILD_DIR/runtime/app/motiond/motiond"
CTL=("$BUILD_DIR/runtime/app/motionctl/motionctl" --command "$CMD_EP" --stream "$STREAM_EP" --timeout-ms 3000)

DAEMON_PID=""
REC_PID=""
cleanup() {
  [[ -n "$REC_PID" ]] && kill -INT "$REC_PID" 2>/dev/null || true
  if [[ -n "$DAEMON_PID" ]] && kill -0 "$DAEMON_PID" 2>/dev/null; then
    kill -TERM "$DAEMON_PID" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$DAEMON_PID" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$DAEMON_PID" 2>/dev/null || true
  fi
}
trap cleanup EXIT INT TERM

echo "== start motiond ${MODEL_ARGS[*]:-(default model)}"
"$MOTIOND" --config "$ROOT/config/motiond.toml" --command "$CMD_EP" --stream "$STREAM_EP" \
  "${MODEL_ARGS[@]}" "${VIEWER_ARGS[@]}" 2> >(sed 's/^<[0-9]>/  [motiond] /' >&2) &
DAEMON_PID=$!
for i in $(seq 240); do
  if "${CTL[@]}" status >/dev/null 2>&1; then break; fi
  kill -0 "$DAEMON_PID" 2>/dev/null || { echo "demo: motiond exited during startup" >&2; exit 1; }
  sleep 0.5
  [[ $i == 240 ]] && { echo "demo: motiond not ready after 120 s" >&2; exit 1; }
done

if [[ $VIEWER == 1 ]]; then
  URL=$("${CTL[@]}" status 2>/dev/null | sed -n 's/.*"page": *"\([^"]*\)".*/\1/p' | head -n 1)
  echo "== viewer page: ${URL:-http://127.0.0.1:8765/} (open it in a browser; Foxglove/Lichtblick:"
  echo "   Open connection > Foxglove WebSocket > ws://${URL#http://})"
  [[ -n "${VIEWER_WAIT:-}" ]] && { echo "   (waiting ${VIEWER_WAIT} s before the script starts)"; sleep "$VIEWER_WAIT"; }
fi

echo "== record the stream to $OUT.npy / $OUT.json (40 s)"
"${CTL[@]}" record "$OUT" --seconds 40 &
REC_PID=$!
sleep 1

say() { echo "\$ motionctl $*"; "${CTL[@]}" "$@" || true; }
say say "walk forward" --seconds 4
say queue "wave right hand" --seconds 3
sleep 4
say say "run" --seconds 3
sleep 3.5
say say "turn left" --seconds 4
say queue "bow" --seconds 3
sleep 5
say say "juggle three balls"          # not in the vocabulary: the error lists known actions
say say "dance happily" --seconds 5
sleep 5.5
say say "walk backward" --seconds 3
say queue "raise both hands" --seconds 3
sleep 6
say stop
sleep 3

echo "== status"
"${CTL[@]}" status || true
wait "$REC_PID" || true
REC_PID=""
if [[ $VIEWER == 1 && -t 0 ]]; then
  # Interactive: the daemon stays up so the page can be tried (its Say box drives it).
  read -r -p "== the viewer page stays up: press Enter to stop motiond " _ || true
fi
echo "== shutdown"
"${CTL[@]}" shutdown || true
for _ in $(seq 50); do kill -0 "$DAEMON_PID" 2>/dev/null || break; sleep 0.1; done
wait "$DAEMON_PID" 2>/dev/null && echo "motiond exited with 0" || echo "motiond exit status $?"
DAEMON_PID=""

echo "== summary of $OUT.json"
/usr/bin/python3 - "$OUT.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
fps = j["fps"]
print(f"{j['frames']} frames ({j['frames'] / fps:.1f} s at {fps} fps), {j['joints']} joints, "
      f"model: {j.get('model', '?')}, filled (dropped) frames: {len(j['filled_frames'])}")
for s in j["segments"]:
    print(f"  frames {s['start']:5d}-{s['end']:5d}  ({(s['end'] - s['start']) / fps:4.1f} s)  {s['text']}")
PY

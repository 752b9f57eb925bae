#!/bin/sh
# CTest: motiond (fake generator) with the viewer on a free port; chromium opens the page,
# checks it loads without console errors, that the skeleton moves (two canvas screenshots
# differ), that a typed "wave right hand" reaches the daemon (the ZeroMQ stream carries the
# replied segment) and shows on the page's timeline, that an unknown action shows the known
# ones; that the robot (config/robots/default_humanoid.toml, driven by the daemon) is drawn
# beside the skeleton; then compares pose arrival times in the page with the ZeroMQ stream's,
# seq by seq.
# Skips (exit 77) only without chromium or node/npm. VIEWER_SCREENSHOT=FILE keeps a screenshot;
# VIEWER_LATENCY_DIR=DIR keeps the recorded times (zmq.json, page.json) for latency.py;
# VIEWER_WEB_ROOT=DIR serves another build of the page ([viewer] web_root), e.g. to compare two.
set -eu
BIN="$1"; SRC="$2"
HERE="$SRC/tests/viewer_web"
CHROMIUM="${CHROMIUM:-}"
for c in chromium chromium-browser google-chrome; do
  [ -n "$CHROMIUM" ] && break
  CHROMIUM=$(command -v "$c" 2>/dev/null || true)
done
if [ -z "$CHROMIUM" ]; then
  echo "SKIP: chromium not found (scripts/install-deps.sh installs Debian's chromium)"
  exit 77
fi
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "SKIP: node/npm not found (scripts/install-deps.sh installs nodejs and npm)"
  exit 77
fi
# With node present the build made the page (target viewer_web); its absence is a failure.
if [ ! -f "$BIN/transports/foxglove/web/dist/index.html" ]; then
  echo "FAIL: $BIN/transports/foxglove/web/dist/index.html missing: build the target viewer_web"
  exit 1
fi
NPM_DIR="$BIN/tests/viewer_web/npm"
mkdir -p "$NPM_DIR"
if ! cmp -s "$HERE/package-lock.json" "$NPM_DIR/package-lock.json" || [ ! -d "$NPM_DIR/node_modules" ]; then
  cp "$HERE/package.json" "$HERE/package-lock.json" "$NPM_DIR/"
  (cd "$NPM_DIR" && npm ci --no-audit --no-fund --loglevel=error)
fi
export NODE_PATH="$NPM_DIR/node_modules"

TAG="/tmp/anim-webtest-$$"
CONF="$TAG.toml"
LOG="$TAG.log"
WEB_ROOT_LINE=""
[ -n "${VIEWER_WEB_ROOT:-}" ] && WEB_ROOT_LINE="web_root = \"$VIEWER_WEB_ROOT\""
cat > "$CONF" <<TOML
[viewer]
enabled = true
port = 0
$WEB_ROOT_LINE
[robot]
retarget = "$TAG.retarget.toml"
[safety]
config = "$SRC/config/safety/default.toml"
TOML
# The fake generator has no toes: the shipped mapping without the toe tasks.
/usr/bin/python3 "$SRC/tests/foxglove/fake_retarget.py" "$SRC/config/robots/default_humanoid.toml" \
  "$SRC/config/robots/default_humanoid.urdf" "$TAG.retarget.toml"
"$BIN/runtime/app/motiond/motiond" --config "$CONF" --fake \
  --command "ipc://$TAG-cmd" --stream "ipc://$TAG-pose" 2>"$LOG" &
PID=$!
ZPID=""
trap 'kill -TERM $PID 2>/dev/null || true; [ -n "$ZPID" ] && kill $ZPID 2>/dev/null; wait $PID 2>/dev/null || true; rm -rf "$CONF" "$LOG" "$TAG".*' EXIT INT TERM
URL=""
for _ in $(seq 1 100); do
  URL=$(sed -n 's/.*viewer page on \(http:[^ ]*\).*/\1/p' "$LOG" | head -n 1)
  [ -n "$URL" ] && break
  kill -0 $PID 2>/dev/null || { cat "$LOG"; echo "motiond exited"; exit 1; }
  sleep 0.1
done
[ -n "$URL" ] || { cat "$LOG"; echo "no viewer page address in the log"; exit 1; }
grep -q "is not built" "$LOG" && { cat "$LOG"; echo "motiond says the page is not built"; exit 1; }
echo "viewer page at $URL ($CHROMIUM)"
/usr/bin/python3 "$HERE/zmq_times.py" "ipc://$TAG-pose" "$TAG.zmq.json" 90 "$TAG.page.json" &
ZPID=$!
node "$HERE/viewer_page.test.js" "$URL" "$CHROMIUM" "$TAG.page.json" "${VIEWER_SCREENSHOT:-$TAG.shot.png}"
wait $ZPID
ZPID=""
if [ -n "${VIEWER_LATENCY_DIR:-}" ]; then
  mkdir -p "$VIEWER_LATENCY_DIR" && cp "$TAG.zmq.json" "$TAG.page.json" "$VIEWER_LATENCY_DIR/"
fi
/usr/bin/python3 "$HERE/latency.py" "$TAG.zmq.json" "$TAG.page.json"

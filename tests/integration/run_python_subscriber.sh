#!/bin/sh
# CTest: start motiond (fake generator) and check examples/python/subscribe.py decodes the
# stream with Debian's python3-zmq / python3-msgpack (/usr/bin/python3, not a pyenv one).
set -eu
BIN="$1"; SRC="$2"
TAG="/tmp/anim-pytest-$$"
"$BIN/runtime/app/motiond/motiond" --config "$SRC/config/motiond.toml" --fake \
  --command "ipc://$TAG-cmd" --stream "ipc://$TAG-pose" &
PID=$!
trap 'kill -TERM $PID 2>/dev/null || true; wait $PID 2>/dev/null || true' EXIT INT TERM
/usr/bin/python3 "$SRC/examples/python/subscribe.py" --endpoint "ipc://$TAG-pose" --count 20 --timeout 20 --check

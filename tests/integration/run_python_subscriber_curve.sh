#!/bin/sh
# CTest: motiond with CURVE (keys from motionctl keygen); examples/python/subscribe.py decodes
# the stream with the client's keys and gets nothing without them.
set -eu
BIN="$1"; SRC="$2"
TAG="/tmp/anim-pycurve-$$"
mkdir -p "$TAG"
for who in server client; do "$BIN/runtime/app/motionctl/motionctl" keygen "$TAG/$who" >/dev/null; done
cp "$TAG/client.pub" "$TAG/clients.allow"
printf '[zmq]\ncurve_secret_key_file = "%s"\ncurve_clients_file = "%s"\n' \
  "$TAG/server.key" "$TAG/clients.allow" > "$TAG/motiond.toml"
"$BIN/runtime/app/motiond/motiond" --config "$TAG/motiond.toml" --fake \
  --command "ipc://$TAG/cmd" --stream "ipc://$TAG/pose" &
PID=$!
trap 'kill -TERM $PID 2>/dev/null || true; wait $PID 2>/dev/null || true; rm -rf "$TAG"' EXIT INT TERM
/usr/bin/python3 "$SRC/examples/python/subscribe.py" --endpoint "ipc://$TAG/pose" --count 20 \
  --timeout 20 --check --server-key "$TAG/server.pub" --key "$TAG/client.key"
if /usr/bin/python3 "$SRC/examples/python/subscribe.py" --endpoint "ipc://$TAG/pose" --count 1 \
  --timeout 3 >/dev/null 2>&1; then
  echo "FAIL: a subscriber without keys received poses" >&2
  exit 1
fi
echo "keyless subscriber got nothing, as it should"

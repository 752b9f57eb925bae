#!/usr/bin/python3
"""Subscribe to motiond's pose stream and print poses (docs/protocol.md, "Stream").

Needs Debian's python3-zmq and python3-msgpack:  sudo apt-get install python3-zmq python3-msgpack
Run with /usr/bin/python3 (a pyenv/venv python may lack these modules):

    /usr/bin/python3 examples/python/subscribe.py --endpoint tcp://127.0.0.1:5561

Each message is two frames: [topic, msgpack map]. "meta" (1 Hz) carries joint names, units,
frame and quaternion order, so a subscriber that joins late can decode everything after it.

With CURVE on the daemon (docs/protocol.md, "Security") pass the server's public key file and
this client's secret key file, both as `motionctl keygen` writes them:

    /usr/bin/python3 examples/python/subscribe.py --endpoint tcp://robot:5561 \
        --server-key server.pub --key client.key
"""
import argparse
import os
import re
import stat
import sys
import time

import msgpack
import zmq


KEY_LINE = re.compile(r'^(public-key|secret-key)\s*=\s*"([^"]{40})"\s*(#.*)?$')


def read_key(path, name):
    """The one `name` ("public-key" or "secret-key") line of a motionctl keygen file."""
    found = None
    with open(path, encoding="ascii") as f:
        if name == "secret-key" and stat.S_IMODE(os.fstat(f.fileno()).st_mode) & 0o077:
            sys.exit(f"{path}: mode {stat.S_IMODE(os.fstat(f.fileno()).st_mode):04o} lets other "
                     f"users read this CURVE secret key; run: chmod 600 {path}")
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            m = KEY_LINE.match(line)
            if not m:
                sys.exit(f"{path}:{n}: expected a comment or a line {name} = \"<40 Z85 characters>\"")
            if m.group(1) == name:
                found = m.group(2)
    if found is None:
        sys.exit(f"{path}: no {name} line")
    return found.encode("ascii")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--endpoint", default="tcp://127.0.0.1:5561")
    ap.add_argument("--count", type=int, default=0, help="exit after N pose messages (0: forever)")
    ap.add_argument("--timeout", type=float, default=10.0, help="give up after this many seconds without data")
    ap.add_argument("--check", action="store_true", help="validate every field (used by the test suite)")
    ap.add_argument("--server-key", help="CURVE: the server's public key file (.pub)")
    ap.add_argument("--key", help="CURVE: this client's secret key file (.key, mode 0600)")
    args = ap.parse_args()

    sock = zmq.Context.instance().socket(zmq.SUB)
    if args.server_key or args.key:
        if not (args.server_key and args.key):
            sys.exit("CURVE needs both --server-key and --key")
        secret = read_key(args.key, "secret-key")
        sock.curve_serverkey = read_key(args.server_key, "public-key")
        sock.curve_secretkey = secret
        sock.curve_publickey = zmq.curve_public(secret)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(args.timeout * 1000))
    for topic in (b"pose", b"meta"):
        sock.setsockopt(zmq.SUBSCRIBE, topic)
    sock.connect(args.endpoint)

    meta, poses, last_seq = None, 0, None
    while args.count == 0 or poses < args.count or meta is None:
        try:
            topic, payload = sock.recv_multipart()
        except zmq.Again:
            print(f"no data from {args.endpoint} for {args.timeout} s", file=sys.stderr)
            return 1
        msg = msgpack.unpackb(payload, raw=False)
        if msg.get("v") != 1:
            print(f"unsupported protocol version {msg.get('v')}", file=sys.stderr)
            return 1
        if topic == b"meta":
            meta = msg
            print(f"meta: {meta['joint_count']} joints {meta['joint_names'][:4]}..., "
                  f"{meta['fps']} fps model, {meta['rate_hz']} Hz stream, units {meta['units']}, "
                  f"quaternions {meta['quat_order']}, model: {meta['model']}")
            continue
        poses += 1
        joints = msg["joints"]  # flat [x0, y0, z0, x1, ...] in metres, meta["joint_names"] order
        if args.check:
            assert isinstance(msg["seq"], int) and (last_seq is None or msg["seq"] > last_seq)
            assert isinstance(msg["t_mono_ns"], int) and isinstance(msg["t_wall_ns"], int)
            assert abs(msg["t_wall_ns"] / 1e9 - time.time()) < 60, "t_wall_ns is not CLOCK_REALTIME"
            assert len(msg["root_pos"]) == 3 and len(msg["root_quat"]) == 4
            assert abs(sum(q * q for q in msg["root_quat"]) - 1.0) < 1e-4
            assert len(joints) % 3 == 0 and len(joints) > 0
            if meta is not None:
                assert len(joints) == 3 * meta["joint_count"]
            assert isinstance(msg["segment_id"], int) and isinstance(msg["text"], str)
            assert isinstance(msg["holding"], bool) and isinstance(msg["frame"], float)
        last_seq = msg["seq"]
        x, y, z = msg["root_pos"]
        print(f"seq {msg['seq']:7d} frame {msg['frame']:8.2f} segment {msg['segment_id']} "
              f"'{msg['text']}' root ({x:+.2f}, {y:+.2f}, {z:+.2f}) m, {len(joints) // 3} joints"
              f"{' HOLD' if msg['holding'] else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Records when each ZeroMQ `pose` message arrives (wall clock, ms), with its seq, time and
segment, for the viewer page test. Stops after SECONDS or once the page test wrote its file.
Usage: zmq_times.py STREAM_EP OUT.json SECONDS [STOP_FILE]"""
import json
import os
import sys
import time

import msgpack
import zmq


def main():
    ep, out, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    stop = sys.argv[4] if len(sys.argv) > 4 else None
    sub = zmq.Context.instance().socket(zmq.SUB)
    sub.setsockopt(zmq.LINGER, 0)
    sub.setsockopt(zmq.RCVTIMEO, 1000)
    sub.setsockopt(zmq.RCVHWM, 10000)
    sub.setsockopt(zmq.SUBSCRIBE, b"pose")
    sub.connect(ep)
    poses = {}
    end = time.time() + seconds
    while time.time() < end and not (stop and os.path.exists(stop)):
        try:
            _, payload = sub.recv_multipart()
        except zmq.Again:
            continue
        recv_ms = time.time() * 1e3
        m = msgpack.unpackb(payload, raw=False)
        poses[m["seq"]] = {"recv_ms": recv_ms, "t_wall_ns": m["t_wall_ns"],
                           "segment_id": m["segment_id"], "text": m["text"]}
    json.dump({"poses": poses}, open(out, "w"))
    print(f"zmq: {len(poses)} poses recorded")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Records motiond's ZeroMQ `pose` messages (and `joints` when it drives a robot) for the
Foxglove client test, after asking for a segment change ("wave right hand") so the timeline has
something to show.
Usage: zmq_record.py COMMAND_EP STREAM_EP OUT.json SECONDS"""
import json
import sys
import time

import msgpack
import zmq


def main():
    cmd_ep, stream_ep, out, seconds = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    ctx = zmq.Context.instance()
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.LINGER, 0)
    sub.setsockopt(zmq.RCVTIMEO, 5000)
    sub.setsockopt(zmq.SUBSCRIBE, b"pose")
    sub.setsockopt(zmq.SUBSCRIBE, b"meta")
    sub.setsockopt(zmq.SUBSCRIBE, b"joints")
    sub.connect(stream_ep)
    req = ctx.socket(zmq.REQ)
    req.setsockopt(zmq.LINGER, 0)
    req.setsockopt(zmq.RCVTIMEO, 5000)
    req.connect(cmd_ep)
    req.send(msgpack.packb({"v": 1, "op": "say", "text": "wave right hand", "seconds": 30}))
    reply = msgpack.unpackb(req.recv(), raw=False)
    assert reply.get("ok"), reply
    poses, joints, meta = {}, {}, None
    end = time.time() + seconds
    while time.time() < end:
        topic, payload = sub.recv_multipart()
        m = msgpack.unpackb(payload, raw=False)
        if topic == b"meta":
            meta = {"joint_names": m["joint_names"], "parents": m["parents"], "rate_hz": m["rate_hz"],
                    "robot": m.get("robot")}
            continue
        if topic == b"joints":
            joints[m["seq"]] = {"position": m["position"], "root": m["root"],
                                "t_wall_ns": m["t_wall_ns"], "state": m["state"]}
            continue
        poses[m["seq"]] = {"joints": m["joints"], "t_wall_ns": m["t_wall_ns"],
                           "segment_id": m["segment_id"], "text": m["text"]}
    json.dump({"meta": meta, "poses": poses, "joints": joints, "say": reply}, open(out, "w"))
    print(f"zmq: {len(poses)} poses, {len(joints)} joints messages recorded, "
          f"say -> segment {reply['segment_id']}")


if __name__ == "__main__":
    main()

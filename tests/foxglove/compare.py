#!/usr/bin/python3
"""Checks what the Foxglove client decoded against the ZeroMQ pose stream, seq by seq: joint
positions (exact float32, axes z-up: x = z, y = x, z = y), timestamps, segment ids, the jerk
recomputed from the ZeroMQ joints, and that the timeline showed the commanded segment.
Usage: compare.py ZMQ.json FOXGLOVE.json"""
import json
import sys

import numpy as np


def main():
    z = json.load(open(sys.argv[1]))
    f = json.load(open(sys.argv[2]))
    poses = {int(k): v for k, v in z["poses"].items()}
    meta = z["meta"]
    assert meta, "no meta message from the ZeroMQ stream"
    names, parents, rate = meta["joint_names"], meta["parents"], meta["rate_hz"]
    J = len(names)
    matched = 0
    for item in f["skeleton"]:
        e = item["msg"]["entities"][0]
        md = {kv["key"]: kv["value"] for kv in e["metadata"]}
        seq = int(md["seq"])
        if seq not in poses:
            continue
        p = poses[seq]
        zj = np.asarray(p["joints"], dtype=np.float32).reshape(J, 3)
        fj = np.asarray([[s["pose"]["position"][a] for a in "xyz"] for s in e["spheres"]],
                        dtype=np.float32)
        assert fj.shape == (J, 3), f"seq {seq}: {fj.shape} spheres for {J} joints"
        assert np.array_equal(fj, zj[:, [2, 0, 1]]), f"seq {seq}: joint positions differ"
        bones = sum(1 for q in parents if q >= 0)
        assert len(e["lines"][0]["points"]) == 2 * bones, f"seq {seq}: bone count"
        ts = e["timestamp"]["sec"] * 1_000_000_000 + e["timestamp"]["nsec"]
        assert ts == p["t_wall_ns"] == int(item["timestamp"]), f"seq {seq}: timestamps differ"
        assert int(md["segment_id"]) == p["segment_id"], f"seq {seq}: segment id"
        matched += 1
    assert matched >= 50, f"only {matched} scene updates matched a ZeroMQ pose by seq"

    jerk_checked = 0
    for item in f["jerk"]:
        m = item["msg"]
        seq = m["seq"]
        if not all(s in poses for s in range(seq - 3, seq + 1)):
            continue
        w = [np.asarray(poses[s]["joints"], dtype=np.float64).reshape(J, 3)
             for s in range(seq - 3, seq + 1)]
        d3 = (w[3] - 3 * w[2] + 3 * w[1] - w[0]) * rate ** 3
        per_joint = np.linalg.norm(d3, axis=1)
        assert abs(per_joint.mean() - m["mean_jerk"]) <= 1e-6 * max(1.0, per_joint.mean()), \
            f"seq {seq}: mean jerk {m['mean_jerk']} != {per_joint.mean()} from ZeroMQ"
        assert abs(per_joint.max() - m["max_jerk"]) <= 1e-6 * max(1.0, per_joint.max()), \
            f"seq {seq}: max jerk {m['max_jerk']} != {per_joint.max()} from ZeroMQ"
        jerk_checked += 1
    assert jerk_checked >= 40, f"only {jerk_checked} jerk messages checked"

    t = f["timing"]
    assert len(t) >= 50, "timing messages"
    intervals = [x["msg"]["interval_ms"] for x in t]
    assert abs(float(np.median(intervals)) - 1000.0 / rate) < 2.0, "median pose interval"
    lat = sorted(x["msg"]["viewer_latency_ms"] for x in t)
    assert all(x["msg"]["state"] == "no_robot" for x in f["safety"]) and len(f["safety"]) >= 50
    seg = z["say"]["segment_id"]
    assert any(x["msg"]["current_segment_id"] == seg and x["msg"]["current_text"] == "wave right hand"
               for x in f["timeline"]), "the timeline never showed the commanded segment"
    assert len(f["publisher"]) >= 1 and "jitter_p99_us" in f["publisher"][-1]["msg"]
    print(f"compare: {matched} scene updates equal to the ZeroMQ poses of the same seq, "
          f"{jerk_checked} jerk values equal to the ZeroMQ-derived jerk, timeline showed "
          f"segment {seg}; viewer latency p50 {lat[len(lat) // 2]:.2f} ms, max {lat[-1]:.2f} ms")


if __name__ == "__main__":
    main()

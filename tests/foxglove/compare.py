#!/usr/bin/python3
"""Checks what the Foxglove client decoded against the ZeroMQ pose stream, seq by seq: joint
positions (exact float32, axes z-up: x = z, y = x, z = y), timestamps, segment ids, the jerk
recomputed from the ZeroMQ joints, and that the timeline showed the commanded segment. With a
URDF (the daemon drives that robot): the robot's FrameTransforms and SceneUpdate against forward
kinematics, computed here from the URDF, of the ZeroMQ `joints` message with the same t_wall_ns.
Usage: compare.py ZMQ.json FOXGLOVE.json [ROBOT.urdf]"""
import json
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np


def rpy_matrix(r, p, y):
    """URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis, a):
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * (kx @ kx)


def homog(rot, t):
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = t
    return m


def quat_matrix(x, y, z, w):
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class Urdf:
    """Just enough URDF for FK: the base (the child of a floating joint from the root, else the
    root link) and every revolute / continuous / prismatic / fixed joint below it."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.joints = []
        for j in root.findall("joint"):
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            ax = j.find("axis")
            axis = [float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()]
            self.joints.append({"name": j.get("name"), "type": j.get("type"),
                                "parent": j.find("parent").get("link"),
                                "child": j.find("child").get("link"),
                                "origin": homog(rpy_matrix(*rpy), xyz), "axis": axis})
        children = {j["child"] for j in self.joints}
        self.base = [l.get("name") for l in root.findall("link") if l.get("name") not in children][0]
        for j in self.joints:
            if j["parent"] == self.base and j["type"] == "floating":
                self.base = j["child"]

        # Parents before children, once (fk() is called per message).
        known, order, pending = {self.base}, [], [j for j in self.joints if j["type"] != "floating"]
        while pending:
            left = []
            for j in pending:
                if j["parent"] in known:
                    order.append(j)
                    known.add(j["child"])
                else:
                    left.append(j)
            assert len(left) < len(pending), "URDF joints not connected to the base"
            pending = left
        self.order = order

    def fk(self, base_pose, q):
        """World 4x4 of every link below the base; q maps joint name -> position."""
        world = {self.base: base_pose}
        for j in self.order:
            m = world[j["parent"]] @ j["origin"]
            if j["type"] in ("revolute", "continuous"):
                m = m @ homog(axis_angle(j["axis"], q[j["name"]]), [0, 0, 0])
            elif j["type"] == "prismatic":
                a = np.asarray(j["axis"]) / np.linalg.norm(j["axis"])
                m = m @ homog(np.eye(3), a * q[j["name"]])
            world[j["child"]] = m
        return world


def tf_matrix(t):
    r, v = t["rotation"], t["translation"]
    return homog(quat_matrix(r["x"], r["y"], r["z"], r["w"]), [v["x"], v["y"], v["z"]])


def check_robot(z, f, urdf_path):
    model = Urdf(urdf_path)
    names = z["meta"]["robot"]["joint_names"]
    by_time = {j["t_wall_ns"]: (int(seq), j) for seq, j in z["joints"].items()}
    assert len(by_time) >= 50, f"only {len(by_time)} ZeroMQ joints messages"
    tf_checked, worst, spread = 0, 0.0, []
    for item in f["robot_tf"]:
        ts = int(item["timestamp"])
        if ts not in by_time:
            continue
        seq, j = by_time[ts]
        tfs = item["msg"]["transforms"]
        assert tfs[0]["parent_frame_id"] == "motion" and tfs[0]["child_frame_id"] == "robot_world"
        off = tfs[0]["translation"]
        assert (off["x"], off["y"], off["z"]) == (0.0, -1.2, 0.0), f"robot_world offset {off}"
        # The base transform is the joints message's root (position: the same float32 values).
        base_tf = tfs[1]
        assert base_tf["parent_frame_id"] == "robot_world" and base_tf["child_frame_id"] == model.base
        root = j["root"]
        assert [base_tf["translation"][a] for a in "xyz"] == root[:3], f"seq {seq}: base position"
        rq = np.asarray([base_tf["rotation"][a] for a in "xyzw"])
        rq0 = np.asarray(root[3:], dtype=float) / np.linalg.norm(root[3:])
        assert min(np.abs(rq - rq0).max(), np.abs(rq + rq0).max()) < 1e-6, f"seq {seq}: base rotation"
        q = dict(zip(names, j["position"]))
        want = model.fk(homog(quat_matrix(*root[3:]), root[:3]), q)
        world = {"motion": np.eye(4)}
        for t in tfs:
            assert t["parent_frame_id"] in world, f"seq {seq}: {t['child_frame_id']} before its parent"
            world[t["child_frame_id"]] = world[t["parent_frame_id"]] @ tf_matrix(t)
            s = t["timestamp"]["sec"] * 1_000_000_000 + t["timestamp"]["nsec"]
            assert s == ts, f"seq {seq}: transform timestamp"
        assert set(want) == set(world) - {"motion", "robot_world"}, f"seq {seq}: link set"
        to_robot_world = np.linalg.inv(world["robot_world"])
        for link, m in want.items():
            got = to_robot_world @ world[link]
            worst = max(worst, float(np.abs(got - m).max()))
        spread.append(j["position"])
        tf_checked += 1
    assert tf_checked >= 50, f"only {tf_checked} robot transforms matched a ZeroMQ joints message"
    assert worst < 1e-6, f"robot transforms differ from FK of the ZeroMQ joints by {worst}"
    moved = float(np.ptp(np.asarray(spread), axis=0).max())
    assert moved > 0.05, f"the robot's joints hardly moved ({moved} rad): nothing was checked"

    scene_checked = 0
    for item in f["robot_scene"]:
        e = item["msg"]["entities"][0]
        md = {kv["key"]: kv["value"] for kv in e["metadata"]}
        seq = md["seq"]
        if seq not in z["joints"]:
            continue
        j = z["joints"][seq]
        assert int(item["timestamp"]) == j["t_wall_ns"], f"seq {seq}: scene timestamp"
        root = j["root"]
        want = model.fk(homog(quat_matrix(*root[3:]), root[:3]), dict(zip(names, j["position"])))
        got = np.asarray([[s["pose"]["position"][a] for a in "xyz"] for s in e["spheres"]])
        ref = np.asarray(sorted(m[:3, 3].tolist() for m in want.values()))
        assert got.shape == ref.shape, f"seq {seq}: {got.shape} spheres for {ref.shape} links"
        assert np.abs(np.asarray(sorted(got.tolist())) - ref).max() < 1e-6, f"seq {seq}: link spheres"
        scene_checked += 1
    assert scene_checked >= 50, f"only {scene_checked} robot scene updates matched"
    states = {x["msg"]["state"] for x in f["safety"]}
    assert "no_robot" not in states and all(x["msg"]["robot"] for x in f["safety"]), states
    return (f"{tf_checked} robot FrameTransforms equal to FK of the ZeroMQ joints of the same "
            f"t_wall_ns (max error {worst:.1e}), {scene_checked} robot scene updates; "
            f"joints moved up to {moved:.2f} rad")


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
    robot = check_robot(z, f, sys.argv[3]) if len(sys.argv) > 3 else None
    if robot is None:
        assert all(x["msg"]["state"] == "no_robot" for x in f["safety"])
        assert not f["robot_tf"] and not f["robot_scene"], "robot messages without a robot"
    assert len(f["safety"]) >= 50
    seg = z["say"]["segment_id"]
    assert any(x["msg"]["current_segment_id"] == seg and x["msg"]["current_text"] == "wave right hand"
               for x in f["timeline"]), "the timeline never showed the commanded segment"
    assert len(f["publisher"]) >= 1 and "jitter_p99_us" in f["publisher"][-1]["msg"]
    print(f"compare: {matched} scene updates equal to the ZeroMQ poses of the same seq, "
          f"{jerk_checked} jerk values equal to the ZeroMQ-derived jerk, timeline showed "
          f"segment {seg}; viewer latency p50 {lat[len(lat) // 2]:.2f} ms, max {lat[-1]:.2f} ms")
    if robot:
        print(f"compare: {robot}")


if __name__ == "__main__":
    main()

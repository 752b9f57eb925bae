#!/usr/bin/python3
"""Does generated motion show the requested action? Compares one measure per action between
generated single-action clips and every real clip of that label in the dataset cache.

A diffusion model can score well on loss and still answer "bow" with standing, so this looks
at the one thing that makes each action what it is, measured on joints [T, 21, 3] (the Bandai
skeleton the bundles decode to: 0 hips, 2 chest, 4 head, 8 left hand, 12 right hand, 16 left
toe, 20 right toe; +x is the character's left, y up, 30 fps):

  bow               max trunk tilt: angle of hips->head from vertical (deg)
  wave right hand   right-hand motion: mean speed of the right hand relative to the chest
                    after a 5-frame moving average (m/s), so a raised but still hand scores low;
                    0 unless the hand is above the chest in at least half the frames
  wave left hand    the same for the left hand
  raise both hands  lower of the two hands' highest point above the head (m)
  walk, run         root speed over the ground (m/s)
  kick              highest toe lift above its first-frame height (m)
  punch             farthest horizontal reach of a hand from the chest (m)
  turn left/right   heading change, positive = the named direction (deg)

A generated clip "shows" the action when its measure reaches the real clips' 10th percentile
(at least as much as all but the weakest tenth of the real clips; medians show the size).

  bench/model/action_check.py --real real_bow.npy --boundaries 127,216 --action bow \
      gen_bow_1.npy gen_bow_2.npy
"""
import argparse
import sys

import numpy as np

HIPS, CHEST, HEAD, NECK, LHAND, RHAND, LTOE, RTOE, LHIP, RHIP = 0, 2, 4, 3, 8, 12, 16, 20, 13, 17


def tilt(x):
    v = x[:, HEAD] - x[:, HIPS]
    c = v[:, 1] / np.maximum(np.linalg.norm(v, axis=1), 1e-9)
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))).max())


def sway(x, hand, fps):
    k = 5
    if len(x) <= k + 1:
        return 0.0
    rel = x[:, hand] - x[:, CHEST]
    smooth = np.stack([rel[i:i + k].mean(0) for i in range(len(rel) - k)])
    if np.mean(x[:, hand, 1] > x[:, CHEST, 1]) < 0.5:
        return 0.0
    return float(np.linalg.norm(np.diff(smooth, axis=0), axis=1).mean() * fps)


def raise_both(x):
    return float(min((x[:, LHAND, 1] - x[:, HEAD, 1]).max(), (x[:, RHAND, 1] - x[:, HEAD, 1]).max()))


def speed(x, fps):
    d = np.linalg.norm(np.diff(x[:, HIPS][:, [0, 2]], axis=0), axis=1).sum()
    return float(d * fps / max(len(x) - 1, 1))


def kick(x):
    return float(max((x[:, LTOE, 1] - x[0, LTOE, 1]).max(), (x[:, RTOE, 1] - x[0, RTOE, 1]).max()))


def punch(x):
    reach = [np.linalg.norm((x[:, h] - x[:, CHEST])[:, [0, 2]], axis=1).max() for h in (LHAND, RHAND)]
    return float(max(reach))


def heading(x):
    # Facing = the left-hip direction turned -90 deg about y; yaw from its x/z components.
    left = x[:, LHIP] - x[:, RHIP]
    yaw = np.arctan2(-left[:, 2], left[:, 0])
    return np.degrees(np.unwrap(yaw))


def turn(x, sign):
    h = heading(x)
    return float(sign * (h[-1] - h[0]))


def measure(action, x, fps):
    a = action.lower()
    if a.startswith("bow"):
        return "trunk tilt (deg)", tilt(x)
    if a.startswith("wave right"):
        return "right-hand speed (m/s)", sway(x, RHAND, fps)
    if a.startswith("wave left"):
        return "left-hand speed (m/s)", sway(x, LHAND, fps)
    if a.startswith("raise both"):
        return "both hands above head (m)", raise_both(x)
    if a.startswith("walk") or a.startswith("run") or a.startswith("dash"):
        return "root speed (m/s)", speed(x, fps)
    if a.startswith("kick"):
        return "toe lift (m)", kick(x)
    if a.startswith("punch"):
        return "hand reach (m)", punch(x)
    if a.startswith("turn left"):
        return "heading change left (deg)", turn(x, +1)
    if a.startswith("turn right"):
        return "heading change right (deg)", turn(x, -1)
    return None, None


def load(path):
    x = np.load(path).astype(np.float64)
    if x.ndim != 3 or x.shape[1:] != (21, 3):
        sys.exit(f"{path}: expected [T, 21, 3] (Bandai skeleton), got {list(x.shape)}")
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("generated", nargs="+", help="generated joints .npy, one action each")
    ap.add_argument("--action", required=True)
    ap.add_argument("--real", required=True, help="real clips concatenated (motion eval export-clips)")
    ap.add_argument("--boundaries", default="", help="clip starts in --real after 0 (export-clips prints them)")
    ap.add_argument("--frames", default="", help="measure only frames A:B of each generated file "
                    "(one segment of a composition)")
    ap.add_argument("--fps", type=float, default=30.0)
    a = ap.parse_args()
    real = load(a.real)
    cuts = [0] + [int(b) for b in a.boundaries.split(",") if b.strip()] + [len(real)]
    name, _ = measure(a.action, real[:4], a.fps)
    if name is None:
        sys.exit(f"no measure for action '{a.action}'")
    rv = np.array([measure(a.action, real[cuts[i]:cuts[i + 1]], a.fps)[1]
                   for i in range(len(cuts) - 1) if cuts[i + 1] - cuts[i] > 3])
    lo, hi = 0, None
    if a.frames:
        lo, hi = (int(v) for v in a.frames.split(":"))
    gv = np.array([measure(a.action, load(p)[lo:hi], a.fps)[1] for p in a.generated])
    p10 = float(np.percentile(rv, 10))
    shown = int((gv >= p10).sum())
    print(f"{a.action:18s} {name:26s} real n={len(rv):3d} p10 {p10:7.3f} median {np.median(rv):7.3f} | "
          f"generated n={len(gv):2d} median {np.median(gv):7.3f}  shows the action {shown}/{len(gv)}")
    print("  generated: " + " ".join(f"{v:.3f}" for v in gv))


if __name__ == "__main__":
    main()

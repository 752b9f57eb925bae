#!/usr/bin/python3
"""Per-segment smoothness and activity of a joints file ([T, J, 3] float32, metres, 30 fps).

Used to compare samplers (docs/model.md) and generated against real motion:
  jerk      mean over frames of the per-frame jerk the PJ metric uses (third difference,
            L1 over xyz, max over joints) in m/frame^3; real motion is ~0.01-0.05
  activity  mean speed (m/s) of the joints relative to the root after a 5-frame moving
            average, i.e. motion that is not frame-to-frame jitter
  range     largest extent (m) any joint covers relative to the root
  travel    horizontal root displacement (m) from the segment's first to its last frame

  bench/model/segment_stats.py comp.npy --boundaries 120,210 --names walk,wave,bow
"""
import argparse
import sys

import numpy as np


def stats(x, fps):
    rel = x - x[:, :1]
    jerk = np.abs(np.diff(x, n=3, axis=0)).sum(-1).max(-1).mean() if len(x) > 3 else float("nan")
    k = 5
    if len(rel) > k + 1:
        smooth = np.stack([rel[i:i + k].mean(0) for i in range(len(rel) - k)])
        activity = np.linalg.norm(np.diff(smooth, axis=0), axis=-1).mean() * fps
    else:
        activity = float("nan")
    extent = (rel.max(0) - rel.min(0)).max()
    travel = np.linalg.norm(x[-1, 0, [0, 2]] - x[0, 0, [0, 2]])
    return jerk, activity, extent, travel


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("joints", nargs="+", help="joints .npy files [T, J, 3]")
    ap.add_argument("--boundaries", default="", help="segment start frames after 0, e.g. 120,210")
    ap.add_argument("--names", default="", help="segment names, comma separated")
    ap.add_argument("--fps", type=float, default=30.0)
    a = ap.parse_args()
    cuts = [int(b) for b in a.boundaries.split(",") if b.strip()]
    names = [n for n in a.names.split(",") if n]
    for path in a.joints:
        x = np.load(path).astype(np.float64)
        if x.ndim != 3 or x.shape[2] != 3:
            sys.exit(f"{path}: expected [T, J, 3], got {list(x.shape)}")
        edges = [0] + [c for c in cuts if 0 < c < len(x)] + [len(x)]
        print(path)
        for i in range(len(edges) - 1):
            name = names[i] if i < len(names) else f"segment {i + 1}"
            j, act, ext, tr = stats(x[edges[i]:edges[i + 1]], a.fps)
            print(f"  {name:24s} frames {edges[i]:4d}-{edges[i + 1]:4d}  jerk {j:.3f}  "
                  f"activity {act:.2f} m/s  range {ext:.2f} m  travel {tr:.2f} m")


if __name__ == "__main__":
    main()

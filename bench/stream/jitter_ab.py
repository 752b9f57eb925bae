#!/usr/bin/python3
"""Publisher jitter, underruns and say-now latency of two (or more) motiond builds, side by side
on the same machine (issue 20: "publish jitter and latency no worse than before").

Each run is one viewer_jitter.py run with the viewer off: motiond of that build with its own
source tree's config/motiond.toml (the tree the build directory was configured from), but every
build on the same model (--bundle, default this tree's models/default); a random `say` (mode
now) every 1-5 s for SECONDS from 2 s after the daemon is up (fixed seed, so every run gets the
same commands), then status.publisher. A subscriber on the pose topic gives:
- say-now latency: CLOCK_MONOTONIC just before the client sends the `say` to the `t_mono_ns` of
  the first pose carrying the reply's segment id (bench_stream's definition, "request received
  -> first pose of the new segment", from outside the daemon: it adds the IPC hop, tens of us);
- the tick intervals from consecutive pose stamps (the publisher's wake-up time in both the
  callback and the explicit tick): their p99, how many are more than 200 us off the period and
  how many of those fall within 300 ms after a say (random placement would give ~10 %).
Rounds alternate the order, A B then B A, ROUNDS times, so drift of the machine and the slot
in a round hit every build alike (an earlier fixed order put one build always second); the load
average is read before each run, and the CPUs' busy and steal shares (/proc/stat) over it.

Usage: bench/stream/jitter_ab.py LABEL=BUILD_DIR LABEL=BUILD_DIR [...] [--seconds 60]
           [--rounds 4] [--bundle DIR] [--own-bundle LABEL] [--fake]
  e.g. bench/stream/jitter_ab.py old=/work/wt-old/build new=build --seconds 60 --rounds 4
  --own-bundle LABEL: that build runs its own tree's [model] bundle instead (for a tree older
  than the bundle's format); say so next to its figures.
The builds need only the motiond target.

Placement: with one core busy (a training run), the tick's wake-up p99 of one unpinned build
flips between ~50 and ~500 us from run to run with where the scheduler puts the daemon's
threads, which hides any difference between builds. Pin the busy job to one core and run this
script (its daemons inherit the mask) on the other, e.g.
  taskset -a -p -c 1 TRAIN_PID; taskset -c 0 bench/stream/jitter_ab.py old=... new=build"""
import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import viewer_jitter as vj  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("builds", nargs="+", help="LABEL=BUILD_DIR, in the order of each round")
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--bundle", default=os.path.join(vj.ROOT, "models", "default"))
    ap.add_argument("--own-bundle", action="append", default=[], metavar="LABEL",
                    help="this build keeps its own config's [model] bundle (an older tree whose "
                    "code cannot read the current bundle)")
    ap.add_argument("--fake", action="store_true")
    a = ap.parse_args()
    builds = []
    for b in a.builds:
        label, sep, path = b.partition("=")
        if not sep:
            ap.error(f"{b}: expected LABEL=BUILD_DIR")
        builds.append((label, os.path.abspath(path)))
    for label, path in builds:
        own = " and its own [model] bundle" if label in a.own_bundle else ""
        print(f"{label}: {path} (config{own} from {vj.source_dir(path)})")
    print(f"model: {os.path.abspath(a.bundle)}; {a.seconds:.0f} s a run, {a.rounds} rounds\n")
    head = (f"| round | build | {vj.MACHINE_HEAD} | commands | {vj.PUBLISHER_HEAD} | "
            f"{vj.POSE_HEAD} |")
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    rows = {label: [] for label, _ in builds}
    for r in range(a.rounds):
        for label, path in (builds if r % 2 == 0 else builds[::-1]):
            res = vj.run(path, False, a.seconds, a.fake, f"{os.getpid()}-{r}-{label}",
                         bundle=None if label in a.own_bundle else os.path.abspath(a.bundle),
                         poses=True, warmup=2.0)
            rows[label].append(res)
            print(f"| {r + 1} | {label} | {vj.machine_cells(res)} | {res['n']} | "
                  f"{vj.publisher_cells(res['status']['publisher'])} | {vj.pose_cells(res)} |",
                  flush=True)
    print()
    for label, _ in builds:
        rs = rows[label]
        ps = [x["status"]["publisher"] for x in rs]
        lat = [v for x in rs for v in x["lat"]]
        print(f"{label}: jitter p99 median (min-max) {vj.spread([p['jitter_p99_us'] for p in ps])}"
              f" us; jitter max {vj.spread([p['jitter_max_us'] for p in ps])} us; wake p99 "
              f"{vj.spread([p['wake_p99_us'] for p in ps])} us; work p99 "
              f"{vj.spread([p['work_p99_us'] for p in ps])} us; underrun events "
              f"{sum(p['underrun_events'] for p in ps)}; say-now (all runs, n={len(lat)}) p50 "
              f"{vj.fmt(vj.pct(lat, 0.5), '.1f')} ms, p95 {vj.fmt(vj.pct(lat, 0.95), '.1f')} ms, "
              f"per-run p50 {vj.spread([vj.pct(x['lat'], 0.5) for x in rs if x['lat']])} ms")
    base = builds[0][0]
    for label, _ in builds[1:]:
        p99 = {k: [x["status"]["publisher"]["jitter_p99_us"] for x in v] for k, v in rows.items()}
        ratios = [b / x for x, b in zip(p99[base], p99[label]) if x > 0]
        if ratios:
            print(f"{label}/{base} jitter p99 per round: " + ", ".join(f"{x:.2f}" for x in ratios)
                  + f"; median {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    sys.exit(main())

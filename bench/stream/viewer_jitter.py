#!/usr/bin/python3
"""Publisher jitter with the Foxglove viewer off vs on, side by side (issue 21's target: within
10 % and no added underruns). Each run starts motiond, drives it with a random `say` (mode now)
every 1-5 s for SECONDS, then reads status.publisher; "on" runs enable [viewer] and keep a
Foxglove client (tests/foxglove/watch.js, @foxglove/ws-protocol) subscribed to every channel.
Runs alternate off/on ROUNDS times so drift of the machine hits both alike. The load average
(/proc/loadavg, as `uptime` prints it) is read before each run.

Usage: bench/stream/viewer_jitter.py BUILD_DIR [--seconds 60] [--rounds 2] [--fake] [--poses]
  --poses: also subscribe to the pose stream and report say-now latency and the pose-stamp
           figures (as bench/stream/jitter_ab.py does; off by default so the runs match the
           earlier ones, which had no subscriber).
Needs `npm ci` done in BUILD_DIR/tests/foxglove/npm (the foxglove_client test does it).

The pieces (one motiond run, the pose recorder, the figures) are shared with
bench/stream/jitter_ab.py, which compares two motiond builds."""
import argparse
import os
import random
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import msgpack
import zmq

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TEXTS = ["walk forward", "wave right hand", "bow", "run", "turn left", "raise both hands",
         "wave left hand", "turn right", "respond"]
PERIOD_NS = 20_000_000  # [publish] rate_hz = 50 in config/motiond.toml
BIG_US = 200  # a pose interval this far off the period counts as a "big" jitter
NEAR_SAY_S = 0.3  # ... and as "after a say" when it falls this soon after one was sent


def load_avg():
    """The 1/5/15-minute load averages, as `uptime` prints them."""
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def cpu_times():
    """The aggregate line of /proc/stat: user nice system idle iowait irq softirq steal (ticks)."""
    with open("/proc/stat") as f:
        return [int(x) for x in f.readline().split()[1:9]]


def cpu_shares(t0, t1):
    """Busy (not idle/iowait) and steal shares of all CPUs' time between two cpu_times()."""
    d = [b - a for a, b in zip(t0, t1)]
    total = sum(d)
    if total <= 0:
        return None, None
    return 1 - (d[3] + d[4]) / total, d[7] / total


def source_dir(build):
    """The source tree a CMake build directory was configured from (its config/, models/)."""
    with open(os.path.join(build, "CMakeCache.txt")) as f:
        m = re.search(r"^CMAKE_HOME_DIRECTORY:INTERNAL=(.*)$", f.read(), re.M)
    return m.group(1) if m else ROOT


def config_text(src, viewer, bundle=None):
    """SRC's config/motiond.toml, with the viewer on (any free port) if asked and [model] bundle
    replaced by BUNDLE (an absolute path) so that two builds can run the same model."""
    with open(os.path.join(src, "config", "motiond.toml")) as f:
        base = f.read()
    if viewer:
        base = base.replace("[viewer]\nenabled = false", "[viewer]\nenabled = true")
        base = base.replace("port = 8765 ", "port = 0    ")
    if bundle:
        base, n = re.subn(r'^bundle = "[^"]*"', f'bundle = "{bundle}"', base, count=1, flags=re.M)
        if n != 1:
            raise RuntimeError(f"no [model] bundle line in {src}/config/motiond.toml")
    return base


class PoseRecorder(threading.Thread):
    """Subscribes to the pose topic and keeps (seq, t_mono_ns, segment_id) of every pose.
    t_mono_ns is the publisher's wake-up time of that tick (both the callback and the explicit
    tick stamp it so), so consecutive stamps give the tick intervals one by one."""

    def __init__(self, endpoint):
        super().__init__(daemon=True)
        self.sock = zmq.Context.instance().socket(zmq.SUB)
        self.sock.setsockopt(zmq.RCVTIMEO, 200)
        self.sock.setsockopt(zmq.RCVHWM, 1000)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt(zmq.SUBSCRIBE, b"pose")
        self.sock.connect(endpoint)
        self.poses = []
        self.stop = False

    def run(self):
        while not self.stop:
            try:
                topic, payload = self.sock.recv_multipart()
            except zmq.Again:
                continue
            if topic != b"pose":
                continue
            m = msgpack.unpackb(payload, raw=False)
            self.poses.append((m["seq"], m["t_mono_ns"], m["segment_id"]))
        self.sock.close()


def pct(xs, q):
    """Nearest-rank quantile (as bench_stream's pct); None when empty."""
    if not xs:
        return None
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, int(q * len(s) + 0.5) - 1))]


def pose_figures(poses, says):
    """Say-now latency (send -> t_mono_ns of the first pose carrying the reply's segment id) and
    the tick intervals from the pose stamps: lost poses, |interval - period| p99, and how many
    of the big ones (> BIG_US) fall within NEAR_SAY_S after a say was sent."""
    first = {}
    for seq, t, sid in poses:
        first.setdefault(sid, t)
    lat = [(first[sid] - t0) / 1e6 for sid, t0 in says if sid in first]
    missing = sum(1 for sid, _ in says if sid not in first)
    jit, big, near = [], 0, 0
    lost = 0
    sent = sorted(t0 for _, t0 in says)
    j = 0
    for (s0, t0, _), (s1, t1, _) in zip(poses, poses[1:]):
        if s1 != s0 + 1:
            lost += s1 - s0 - 1
            continue
        d = abs(t1 - t0 - PERIOD_NS) / 1000.0
        jit.append(d)
        if d > BIG_US:
            big += 1
            while j < len(sent) and sent[j] <= t1 - NEAR_SAY_S * 1e9:
                j += 1
            if j < len(sent) and sent[j] <= t1:
                near += 1
    # Share of the run's time that lies within NEAR_SAY_S after a say: what `near` would be
    # (as a share of `big`) if the big intervals fell at random.
    span = (poses[-1][1] - poses[0][1]) / 1e9 if len(poses) > 1 else 0.0
    chance = min(1.0, len(says) * NEAR_SAY_S / span) if span > 0 else None
    return dict(lat=lat, missing=missing, stream_p99=pct(jit, 0.99), big=big, near_say=near,
                chance=chance, lost=lost, poses=len(poses))


def run(build, viewer, seconds, fake, tag, bundle=None, poses=False, seed=7, warmup=0.0):
    """One motiond run of BUILD with its own source tree's config. Returns a dict: status (the
    final `status` reply's map), n (commands sent), got (the viewer client's summary), load
    (before the start), busy / steal (shares of both CPUs' time while the commands ran, from
    /proc/stat; steal = time the hypervisor ran something else) and, with POSES, the
    pose_figures() keys. WARMUP: seconds between the
    daemon's "commands on" and the first say (bench_stream waits 2 s: the first interrupt
    after start has no measured cycle time to plan with)."""
    load = load_avg()
    build = os.path.abspath(build)
    cfg = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    src = source_dir(build)
    cfg.write(config_text(src, viewer, bundle))
    cfg.close()
    cmd_ep, pose_ep = f"ipc:///tmp/fx-bench-{tag}-cmd", f"ipc:///tmp/fx-bench-{tag}-pose"
    args = [os.path.join(build, "runtime/app/motiond/motiond"), "--config", cfg.name,
            "--command", cmd_ep, "--stream", pose_ep]
    if fake:
        args.append("--fake")
    log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
    # Run in the build's own source tree: its relative config paths (bundle, safety) resolve there.
    d = subprocess.Popen(args, stderr=log, cwd=src)
    watch = rec = None
    try:
        url = None
        for _ in range(600):
            text = open(log.name).read()
            for line in text.splitlines():
                if "Foxglove viewer on " in line:
                    url = line.split("Foxglove viewer on ")[1].split()[0]
            if (url or not viewer) and "commands on" in text:
                break
            if d.poll() is not None:
                raise RuntimeError("motiond exited: " + text)
            time.sleep(0.1)
        else:
            raise RuntimeError("motiond did not start: " + open(log.name).read())
        if viewer:
            env = dict(os.environ, NODE_PATH=os.path.join(build, "tests/foxglove/npm/node_modules"))
            watch = subprocess.Popen(["node", os.path.join(ROOT, "tests/foxglove/watch.js"), url,
                                      str(seconds + 2)], stdout=subprocess.PIPE, env=env, text=True)
        if poses:
            rec = PoseRecorder(pose_ep)
            rec.start()
        req = zmq.Context.instance().socket(zmq.REQ)
        req.setsockopt(zmq.RCVTIMEO, 5000)
        req.setsockopt(zmq.LINGER, 0)
        req.connect(cmd_ep)

        def call(m):
            req.send(msgpack.packb(dict(v=1, **m)))
            return msgpack.unpackb(req.recv(), raw=False)

        time.sleep(warmup)
        cpu0 = cpu_times()
        rng = random.Random(seed)
        end = time.time() + seconds
        says = []  # (segment id, CLOCK_MONOTONIC ns just before the request was sent)
        while time.time() < end:
            t0 = time.monotonic_ns()
            rep = call({"op": "say", "text": rng.choice(TEXTS), "mode": "now",
                        "seconds": rng.uniform(1, 5)})
            if "segment_id" in rep:
                says.append((rep["segment_id"], t0))
            time.sleep(rng.uniform(1, 5))
        st = call({"op": "status"})["status"]
        busy, steal = cpu_shares(cpu0, cpu_times())
        req.close()
        got = watch.communicate(timeout=30)[0].strip() if watch else ""
        out = dict(status=st, n=len(says), got=got, load=load, busy=busy, steal=steal)
        if rec:
            time.sleep(0.5)  # the last say's first pose
            rec.stop = True
            rec.join(timeout=5)
            out.update(pose_figures(rec.poses, says))
        return out
    finally:
        if rec:
            rec.stop = True
        d.terminate()
        d.wait(timeout=30)
        if watch and watch.poll() is None:
            watch.kill()
        os.unlink(cfg.name)
        os.unlink(log.name)


def fmt(x, spec=".0f"):
    return "-" if x is None else format(x, spec)


def percent(x):
    return None if x is None else 100 * x


def machine_cells(r):
    """load 1/5/15 before | CPU busy / steal % during the run."""
    return f"{r['load']} | {fmt(percent(r['busy']))} / {fmt(percent(r['steal']), '.1f')}"


MACHINE_HEAD = "load 1/5/15 | CPU busy / steal (%)"


def publisher_cells(p):
    """published | jitter p50 / p99 / max | wake p99 | work p99 | underruns | late ticks."""
    return (f"{p['published']} | {p['jitter_p50_us']:.0f} / {p['jitter_p99_us']:.0f} / "
            f"{p['jitter_max_us']:.0f} | {p['wake_p99_us']:.0f} | {p['work_p99_us']:.0f} | "
            f"{p['underrun_events']} / {p['underrun_ticks']} | {p['late_ticks']}")


PUBLISHER_HEAD = ("published | jitter p50 / p99 / max (us) | wake p99 (us) | work p99 (us) | "
                  "underruns (events / ticks) | late ticks")


def pose_cells(r):
    """say-now p50 / p95 / max (n, missing) | pose-stamp jitter p99 | big (> BIG_US) / after a
    say | poses lost."""
    lat = r["lat"]
    return (f"{fmt(pct(lat, 0.5), '.1f')} / {fmt(pct(lat, 0.95), '.1f')} / "
            f"{fmt(pct(lat, 1.0), '.1f')} ({len(lat)}, {r['missing']}) | {fmt(r['stream_p99'])} | "
            f"{r['big']} / {r['near_say']} ({fmt(percent(r['chance']))} % by chance) "
            f"| {r['lost']}")


POSE_HEAD = (f"say-now ms p50 / p95 / max (n, missing) | pose-stamp jitter p99 (us) | "
             f"intervals > {BIG_US} us / of them <= {NEAR_SAY_S * 1000:.0f} ms after a say | "
             "poses lost")


def spread(xs):
    """median (min-max) of a list of numbers."""
    return f"{statistics.median(xs):.0f} ({min(xs):.0f}-{max(xs):.0f})"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--fake", action="store_true")
    ap.add_argument("--poses", action="store_true")
    a = ap.parse_args()
    head = f"| run | viewer | {MACHINE_HEAD} | commands | {PUBLISHER_HEAD} | "
    head += f"{POSE_HEAD} | " if a.poses else ""
    head += "viewer: poses / dropped / client dropped / sent |"
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    rows = {False: [], True: []}
    for r in range(a.rounds):
        for viewer in (False, True):
            res = run(a.build, viewer, a.seconds, a.fake, f"{os.getpid()}-{r}-{int(viewer)}",
                      poses=a.poses)
            p = res["status"]["publisher"]
            v = res["status"].get("viewer")
            rows[viewer].append(p)
            vs = (f"{v['poses']} / {v['queue_dropped']} / {v['client_dropped']} / "
                  f"{v['messages_sent']}" if v else "-")
            line = (f"| {r + 1} | {'on' if viewer else 'off'} | {machine_cells(res)} | "
                    f"{res['n']} | {publisher_cells(p)} | ")
            line += f"{pose_cells(res)} | " if a.poses else ""
            print(line + f"{vs} |", flush=True)
            if res["got"]:
                print(f"<!-- client: {res['got']} -->", flush=True)
    print()
    for viewer in (False, True):
        ps = rows[viewer]
        print(f"viewer {'on ' if viewer else 'off'}: jitter p99 median (min-max) "
              f"{spread([x['jitter_p99_us'] for x in ps])} us, mean "
              f"{statistics.mean(x['jitter_p99_us'] for x in ps):.0f} us; work p99 "
              f"{spread([x['work_p99_us'] for x in ps])} us; underrun events "
              f"{sum(x['underrun_events'] for x in ps)}")
    ratios = [on["jitter_p99_us"] / off["jitter_p99_us"]
              for off, on in zip(rows[False], rows[True]) if off["jitter_p99_us"] > 0]
    if ratios:
        print("on/off jitter p99 per round: " + ", ".join(f"{x:.2f}" for x in ratios) +
              f"; median {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    sys.exit(main())

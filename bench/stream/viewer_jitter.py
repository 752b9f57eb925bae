#!/usr/bin/python3
"""Publisher jitter with the Foxglove viewer off vs on, side by side (issue 21's target: within
10 % and no added underruns). Each run starts motiond, drives it with a random `say` every
1-5 s for SECONDS, then reads status.publisher; "on" runs enable [viewer] and keep a Foxglove
client (tests/foxglove/watch.js, @foxglove/ws-protocol) subscribed to every channel. Runs
alternate off/on ROUNDS times so drift of the machine hits both alike.

Usage: bench/stream/viewer_jitter.py BUILD_DIR [--seconds 60] [--rounds 2] [--fake]
Needs `npm ci` done in BUILD_DIR/tests/foxglove/npm (the foxglove_client test does it)."""
import argparse
import os
import random
import subprocess
import sys
import tempfile
import time

import msgpack
import zmq

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TEXTS = ["walk forward", "wave right hand", "bow", "run", "turn left", "raise both hands",
         "wave left hand", "turn right", "respond"]


def run(build, viewer, seconds, fake, tag):
    cfg = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    with open(os.path.join(ROOT, "config", "motiond.toml")) as f:
        base = f.read()
    if viewer:
        base = base.replace("[viewer]\nenabled = false", "[viewer]\nenabled = true")
        base = base.replace("port = 8765 ", "port = 0    ")
    cfg.write(base)
    cfg.close()
    cmd_ep, pose_ep = f"ipc:///tmp/fx-bench-{tag}-cmd", f"ipc:///tmp/fx-bench-{tag}-pose"
    args = [os.path.join(build, "runtime/app/motiond/motiond"), "--config", cfg.name,
            "--command", cmd_ep, "--stream", pose_ep]
    if fake:
        args.append("--fake")
    log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
    d = subprocess.Popen(args, stderr=log)
    watch = None
    try:
        url = None
        for _ in range(600):
            text = open(log.name).read()
            for line in text.splitlines():
                if "Foxglove viewer on " in line:
                    url = line.split("Foxglove viewer on ")[1].split()[0]
            if (url or not viewer) and "commands on" in text:
                break
            time.sleep(0.1)
        else:
            raise RuntimeError("motiond did not start: " + open(log.name).read())
        if viewer:
            env = dict(os.environ, NODE_PATH=os.path.join(build, "tests/foxglove/npm/node_modules"))
            watch = subprocess.Popen(["node", os.path.join(ROOT, "tests/foxglove/watch.js"), url,
                                      str(seconds + 2)], stdout=subprocess.PIPE, env=env, text=True)
        req = zmq.Context.instance().socket(zmq.REQ)
        req.setsockopt(zmq.RCVTIMEO, 5000)
        req.setsockopt(zmq.LINGER, 0)
        req.connect(cmd_ep)

        def call(m):
            req.send(msgpack.packb(dict(v=1, **m)))
            return msgpack.unpackb(req.recv(), raw=False)

        rng = random.Random(7)
        end = time.time() + seconds
        n = 0
        while time.time() < end:
            call({"op": "say", "text": rng.choice(TEXTS), "seconds": rng.uniform(1, 5)})
            n += 1
            time.sleep(rng.uniform(1, 5))
        st = call({"op": "status"})["status"]
        got = watch.communicate(timeout=30)[0].strip() if watch else ""
        return st, n, got
    finally:
        d.terminate()
        d.wait(timeout=30)
        if watch and watch.poll() is None:
            watch.kill()
        os.unlink(cfg.name)
        os.unlink(log.name)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--fake", action="store_true")
    a = ap.parse_args()
    print("| run | viewer | commands | published | jitter p50 / p99 / max (us) | wake p99 (us) | "
          "work p99 (us) | underruns (events / ticks) | late ticks | viewer: poses / dropped / client dropped / sent |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = {False: [], True: []}
    for r in range(a.rounds):
        for viewer in (False, True):
            st, n, got = run(a.build, viewer, a.seconds, a.fake, f"{os.getpid()}-{r}-{int(viewer)}")
            p = st["publisher"]
            v = st.get("viewer")
            rows[viewer].append(p)
            vs = (f"{v['poses']} / {v['queue_dropped']} / {v['client_dropped']} / {v['messages_sent']}"
                  if v else "-")
            print(f"| {r + 1} | {'on' if viewer else 'off'} | {n} | {p['published']} | "
                  f"{p['jitter_p50_us']:.0f} / {p['jitter_p99_us']:.0f} / {p['jitter_max_us']:.0f} | "
                  f"{p['wake_p99_us']:.0f} | {p['work_p99_us']:.0f} | {p['underrun_events']} / "
                  f"{p['underrun_ticks']} | {p['late_ticks']} | {vs} |", flush=True)
            if got:
                print(f"<!-- client: {got} -->", flush=True)
    for viewer in (False, True):
        ps = rows[viewer]
        mean = lambda k: sum(x[k] for x in ps) / len(ps)
        print(f"\nmean {'on ' if viewer else 'off'}: jitter p99 {mean('jitter_p99_us'):.0f} us, "
              f"work p99 {mean('work_p99_us'):.0f} us, underrun events "
              f"{sum(x['underrun_events'] for x in ps)}")


if __name__ == "__main__":
    sys.exit(main())

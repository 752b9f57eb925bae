#!/usr/bin/python3
"""The viewer page test's checks against the ZeroMQ stream: the segment the page's "say"
created is on the stream with its text, and the page got the same poses (seq) shortly after
ZeroMQ did. Prints the page-minus-ZeroMQ arrival latency; fails when its median is over
100 ms. Then splits the page's latency into stages, each as time after the pose's publish tick
(its t_wall): the daemon's viewer drain (/motion/timing viewer_latency_ms), the ZeroMQ
subscriber, the page's probe worker (its own WebSocket on a thread that does not draw), the
page's main thread (message handler) and the frame that drew the pose; and
how much of the main thread's wait (probe worker -> handler) was spent in the page's own
animation frames. Usage: latency.py ZMQ.json PAGE.json"""
import bisect
import json
import sys


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


def line(name, xs):
    return (f"  {name:<40} p50 {pct(xs, 0.5):6.1f}  p95 {pct(xs, 0.95):6.1f}  "
            f"max {max(xs) if xs else float('nan'):6.1f}  (n {len(xs)})")


def overlap(intervals, starts, a, b):
    """Time of [a, b] covered by the sorted, non-overlapping intervals (start, end)."""
    i = max(0, bisect.bisect_right(starts, a) - 1)
    t = 0.0
    while i < len(intervals) and intervals[i][0] < b:
        s, e = intervals[i]
        t += max(0.0, min(b, e) - max(a, s))
        i += 1
    return t


def frame_ends(page):
    """(starts, ends) of the page's animation frames: a frame holds the main thread from its
    callback until its commit is done, i.e. until the task after it ran (committed_ms) or the
    next frame began, whichever is first (that task can queue behind others)."""
    frames = sorted(page.get("frames") or [], key=lambda f: f["start_ms"])
    starts = [f["start_ms"] for f in frames]
    ends = []
    for i, f in enumerate(frames):
        e = f.get("committed_ms") or float("inf")
        if i + 1 < len(frames):
            e = min(e, starts[i + 1])
        ends.append(max(e, f["start_ms"] + f["render_ms"] + f["plots_ms"]))
    return frames, starts, ends


def shown_at(a, starts, ends):
    """When the frame that drew arrival a had committed (None: not drawn, or the last frame)."""
    if a["drawn_ms"] is None:
        return None
    i = bisect.bisect_right(starts, a["drawn_ms"]) - 1
    return ends[i] if 0 <= i < len(ends) and ends[i] != float("inf") else None


def stages(z, page, matched):
    probe = page.get("probe") or {}
    frames, starts, ends = frame_ends(page)
    by_time = {}
    for p in probe.get("skeleton", []):
        by_time.setdefault(p["t_wall_us"], p["recv_ms"])
    drain = {t["seq"]: t["viewer_latency_ms"] for t in probe.get("timing", [])}
    rows = []
    for a, p in matched:
        tick = p["t_wall_ns"] / 1e6
        r = {"zmq": p["recv_ms"] - tick, "main": a["recv_ms"] - tick}
        if a["drawn_ms"] is not None:
            r["drawn"] = a["drawn_ms"] - tick
        sh = shown_at(a, starts, ends)
        if sh is not None:
            r["shown"] = sh - tick
        if a["seq"] in drain:
            r["drain"] = drain[a["seq"]]
        w = by_time.get(p["t_wall_ns"] // 1000)
        if w is not None:
            r["worker"] = w - tick
            r["_w_abs"], r["_m_abs"] = w, a["recv_ms"]
        r["page_zmq"] = a["recv_ms"] - p["recv_ms"]
        rows.append(r)
    col = lambda k, rs=rows: [r[k] for r in rs if k in r]
    print("latency stages, ms after the pose's publish tick (t_wall), poses the page received:")
    print(line("daemon: viewer drain (encode start)", col("drain")))
    print(line("ZeroMQ subscriber receive", col("zmq")))
    print(line("page probe worker receive (own socket)", col("worker")))
    print(line("page main thread: handler start", col("main")))
    print(line("page: frame that drew it: draw calls", col("drawn")))
    print(line("page: that frame committed (shown)", col("shown")))
    wait = [r["main"] - r["worker"] for r in rows if "worker" in r]
    print(line("main-thread wait (handler - worker)", wait))

    if len(frames) > 2:
        span = (frames[-1]["start_ms"] - frames[0]["start_ms"]) / 1e3
        gaps = [b - a for a, b in zip(starts, starts[1:])]
        work = [f["render_ms"] + f["plots_ms"] for f in frames]
        print(f"page frames: {len(frames)} in {span:.1f} s ({len(frames) / span:.1f} fps); "
              f"interval p50 {pct(gaps, 0.5):.1f} p95 {pct(gaps, 0.95):.1f} max {max(gaps):.1f} ms; "
              f"callback (render + plots) p50 {pct(work, 0.5):.1f} p95 {pct(work, 0.95):.1f} "
              f"max {max(work):.1f} ms (render p50 {pct([f['render_ms'] for f in frames], 0.5):.1f}, "
              f"plots p50 {pct([f['plots_ms'] for f in frames], 0.5):.1f})")
        iv = [(s_, e) for s_, e in zip(starts, ends) if e != float("inf")]
        busy_f = [e - s_ for s_, e in iv]
        print(f"page frames, callback start to commit done: p50 {pct(busy_f, 0.5):.1f} "
              f"p95 {pct(busy_f, 0.95):.1f} ms; the main thread is in frames "
              f"{100 * sum(busy_f) / (1e3 * span):.0f} % of the time")
        starts_iv = [s_ for s_, _ in iv]
        lt = page.get("longtasks") or []
        print(f"page long tasks (> 50 ms): {len(lt)}, total {sum(t['ms'] for t in lt):.0f} ms, "
              f"max {max((t['ms'] for t in lt), default=0):.0f} ms")
        w_rows = [r for r in rows if "worker" in r]
        if w_rows:
            cut = pct([r["page_zmq"] for r in w_rows], 0.9)
            for name, sel in (("all", w_rows), (f"tail (page - ZeroMQ >= p90 {cut:.1f} ms)",
                                                [r for r in w_rows if r["page_zmq"] >= cut])):
                tot = sum(max(0.0, r["_m_abs"] - r["_w_abs"]) for r in sel)
                busy = sum(overlap(iv, starts_iv, r["_w_abs"], r["_m_abs"]) for r in sel)
                n = len(sel)
                print(f"  {name}: {n} poses, mean worker {sum(r['worker'] for r in sel) / n:.1f} ms "
                      f"after the tick, main-thread wait {tot / n:.1f} ms of which "
                      f"{busy / n:.1f} ms in the page's frames ({100 * busy / tot if tot else 0:.0f} %)")


def main():
    z = {int(k): v for k, v in json.load(open(sys.argv[1]))["poses"].items()}
    page = json.load(open(sys.argv[2]))
    print(f"page: WebGL {'software (half resolution)' if page.get('software_gl') else 'GPU'}")
    say = page["say_reply"]
    seg = say["segment_id"]
    on_stream = [s for s, p in z.items() if p["segment_id"] == seg]
    assert on_stream, f"segment {seg} of the page's say never appeared on the ZeroMQ stream"
    assert z[on_stream[0]]["text"] == "wave right hand", z[on_stream[0]]["text"]
    recv, drawn, shown, matched = [], [], [], []
    _, starts, ends = frame_ends(page)
    # The page records each pose by its message timestamp (the pose's t_wall, in us) and learns
    # the seq only of those it decoded (the newest at each frame).
    by_us = {p["t_wall_ns"] // 1000: (s, p) for s, p in z.items()}
    for a in page["arrivals"]:
        if "t_wall_us" in a:
            seq, p = by_us.get(a["t_wall_us"], (None, None))
        else:  # a page from before 2026-12-25 (recorded the seq of every pose): same comparison
            seq, p = a["seq"], z.get(a["seq"])
        if p is None:
            continue
        assert a["seq"] is None or a["seq"] == seq, f"pose {seq}: the page has seq {a['seq']}"
        a["seq"] = seq
        matched.append((a, p))
        recv.append(a["recv_ms"] - p["recv_ms"])
        if a["drawn_ms"] is not None:
            drawn.append(a["drawn_ms"] - p["recv_ms"])
        sh = shown_at(a, starts, ends)
        if sh is not None:
            shown.append(sh - p["recv_ms"])
    assert len(recv) >= 100, f"only {len(recv)} page poses matched a ZeroMQ pose"
    print(f"latency: page receive - ZeroMQ receive over {len(recv)} poses (same pose): "
          f"p50 {pct(recv, 0.5):.1f} ms, p95 {pct(recv, 0.95):.1f} ms, max {max(recv):.1f} ms")
    if drawn:
        print(f"latency: page drawn - ZeroMQ receive over {len(drawn)} drawn poses: "
              f"p50 {pct(drawn, 0.5):.1f} ms, p95 {pct(drawn, 0.95):.1f} ms")
    if shown:
        print(f"latency: page shown (frame committed) - ZeroMQ receive over {len(shown)} drawn "
              f"poses: p50 {pct(shown, 0.5):.1f} ms, p95 {pct(shown, 0.95):.1f} ms, "
              f"max {max(shown):.1f} ms")
    stages(z, page, matched)
    print(f"segment {seg} ('wave right hand') from the page's say is on the ZeroMQ stream "
          f"from seq {min(on_stream)}")
    assert pct(recv, 0.5) <= 100.0, f"median page latency {pct(recv, 0.5):.1f} ms over 100 ms"


if __name__ == "__main__":
    main()

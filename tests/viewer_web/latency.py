#!/usr/bin/python3
"""The viewer page test's checks against the ZeroMQ stream: the segment the page's "say"
created is on the stream with its text, and the page got the same poses (seq) shortly after
ZeroMQ did. Prints the page-minus-ZeroMQ arrival latency; fails when its median is over
100 ms. Usage: latency.py ZMQ.json PAGE.json"""
import json
import sys


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main():
    z = {int(k): v for k, v in json.load(open(sys.argv[1]))["poses"].items()}
    page = json.load(open(sys.argv[2]))
    say = page["say_reply"]
    seg = say["segment_id"]
    on_stream = [s for s, p in z.items() if p["segment_id"] == seg]
    assert on_stream, f"segment {seg} of the page's say never appeared on the ZeroMQ stream"
    assert z[on_stream[0]]["text"] == "wave right hand", z[on_stream[0]]["text"]
    recv, drawn = [], []
    for a in page["arrivals"]:
        p = z.get(a["seq"])
        if p is None:
            continue
        assert abs(a["t_wall_ms"] - p["t_wall_ns"] / 1e6) < 0.01, f"seq {a['seq']}: pose times differ"
        recv.append(a["recv_ms"] - p["recv_ms"])
        if a["drawn_ms"] is not None:
            drawn.append(a["drawn_ms"] - p["recv_ms"])
    assert len(recv) >= 100, f"only {len(recv)} page poses matched a ZeroMQ pose by seq"
    print(f"latency: page receive - ZeroMQ receive over {len(recv)} poses (same seq): "
          f"p50 {pct(recv, 0.5):.1f} ms, p95 {pct(recv, 0.95):.1f} ms, max {max(recv):.1f} ms")
    if drawn:
        print(f"latency: page drawn - ZeroMQ receive over {len(drawn)} drawn poses: "
              f"p50 {pct(drawn, 0.5):.1f} ms, p95 {pct(drawn, 0.95):.1f} ms")
    print(f"segment {seg} ('wave right hand') from the page's say is on the ZeroMQ stream "
          f"from seq {min(on_stream)}")
    assert pct(recv, 0.5) <= 100.0, f"median page latency {pct(recv, 0.5):.1f} ms over 100 ms"


if __name__ == "__main__":
    main()

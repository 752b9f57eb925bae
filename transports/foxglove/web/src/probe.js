// Latency probe for the browser test (`?probe` in the page's address; off otherwise): a Web
// Worker with its own WebSocket to the daemon, subscribed to /motion/skeleton and
// /motion/timing, records when each pose reaches a renderer thread that neither draws nor runs
// the page's handlers. Compared with the page's own arrival times it splits the page's latency
// into "the daemon and the network" and "waiting for the page's main thread".
// The worker speaks the few foxglove.websocket.v1 messages it needs by hand (advertise ->
// subscribe; binary message data: opcode 1, subscription id u32, timestamp u64, payload).
const WORKER = `
const wallMs = () => performance.timeOrigin + performance.now();
const ws = new WebSocket(self.url, ["foxglove.websocket.v1"]);
ws.binaryType = "arraybuffer";
const subs = new Map();
let next = 1, out = [];
const td = new TextDecoder();
ws.onmessage = (ev) => {
  const recv = wallMs();
  if (typeof ev.data === "string") {
    const m = JSON.parse(ev.data);
    if (m.op !== "advertise") return;
    const want = m.channels.filter((c) => c.topic === "/motion/skeleton" || c.topic === "/motion/timing");
    const s = want.map((c) => { const id = next++; subs.set(id, c.topic); return { id, channelId: c.id }; });
    if (s.length) ws.send(JSON.stringify({ op: "subscribe", subscriptions: s }));
    return;
  }
  const v = new DataView(ev.data);
  if (v.getUint8(0) !== 1) return;
  const topic = subs.get(v.getUint32(1, true));
  const tNs = v.getBigUint64(5, true);
  if (topic === "/motion/skeleton") {
    out.push({ k: "s", t_wall_us: Number(tNs / 1000n), recv_ms: recv });
  } else if (topic === "/motion/timing") {
    const j = JSON.parse(td.decode(new Uint8Array(ev.data, 13)));
    out.push({ k: "t", seq: j.seq, viewer_latency_ms: j.viewer_latency_ms });
  }
};
setInterval(() => { if (out.length) { postMessage(out); out = []; } }, 500);
`;

export function startProbe(url, sink) {
  const blob = new Blob([`self.url = ${JSON.stringify(url)};\n${WORKER}`], { type: "text/javascript" });
  const w = new Worker(URL.createObjectURL(blob));
  w.onmessage = (ev) => {
    for (const r of ev.data) {
      if (r.k === "s") sink.skeleton.push({ t_wall_us: r.t_wall_us, recv_ms: r.recv_ms });
      else sink.timing.push({ seq: r.seq, viewer_latency_ms: r.viewer_latency_ms });
    }
    if (sink.skeleton.length > 6000) sink.skeleton.splice(0, 2000);
    if (sink.timing.length > 6000) sink.timing.splice(0, 2000);
  };
  return w;
}

// motiond's viewer page: subscribes to the daemon's Foxglove channels over the WebSocket on
// the page's own port (docs/protocol.md "Foxglove WebSocket") and sends commands to
// POST /api/command (the ZeroMQ command protocol as JSON). No state lives here that the
// daemon does not send; a reconnect starts from scratch.
import { FoxgloveClient } from "@foxglove/ws-protocol";
import { Scene3D } from "./scene3d.js";
import { drawJerk, drawTimelineBar } from "./plots.js";
import { startProbe } from "./probe.js";

const $ = (id) => document.getElementById(id);
const decoder = new TextDecoder();
const wallMs = () => performance.timeOrigin + performance.now();

// What the page received, for people (the panels) and for the browser test (window.viewer):
// pose arrival times by seq are what the latency check compares with ZeroMQ.
const state = {
  connected: false,
  lastSeq: 0,
  poses: 0,
  arrivals: [], // {seq (once decoded), t_wall_us (pose time), recv_ms, drawn_ms}
  timeline: null,
  jerk: [], // {seq, mean, max}
  safety: null,
  replies: [],
  fps: 30, // model frame rate (serverInfo metadata), for the timeline's time axis
  robot: null, // {updates, links, t_wall_ms} once /motion/robot/transforms arrives
  // Where the page's time goes, for the latency test (tests/viewer_web/latency.py): the last
  // animation frames {start_ms, render_ms, plots_ms, committed_ms}, the main thread's long
  // tasks (> 50 ms) {start_ms, ms}, and with `?probe` the probe worker's pose arrivals and the
  // daemon's drain latency (src/probe.js).
  frames: [],
  longtasks: [],
  probe: null,
};
window.viewer = state;

const scene = new Scene3D($("scene"));
state.software_gl = scene.software;

// Poses and robot frames are drawn, never queued: a message only records its arrival and
// replaces the newest one kept undecoded; the next animation frame decodes and draws that one.
// With software WebGL a frame holds the page's thread for tens of ms (its commit waits for the
// GPU process), so several poses can arrive during one; the older ones are then dropped
// without spending the thread's time on them.
const latest = { skeleton: null, robot: null }; // {data (DataView), arrival} / DataView

function onSkeletonMessage(data, timestamp, recvMs) {
  // The message's timestamp is the pose's t_wall (docs/protocol.md), exact in microseconds.
  const a = { seq: null, t_wall_us: Number(timestamp / 1000n), recv_ms: recvMs, drawn_ms: null };
  state.arrivals.push(a);
  if (state.arrivals.length > 3000) state.arrivals.splice(0, 1000);
  state.poses++;
  latest.skeleton = { data, a };
}

// In the frame: the newest pose into the scene. Returns its arrival record, or null.
function applySkeleton() {
  if (!latest.skeleton) return null;
  const { data, a } = latest.skeleton;
  latest.skeleton = null;
  const msg = JSON.parse(decoder.decode(data));
  const e = msg.entities && msg.entities[0];
  if (!e) return null;
  const md = Object.fromEntries((e.metadata || []).map((kv) => [kv.key, kv.value]));
  const seq = Number(md.seq);
  scene.setPose(e);
  state.lastSeq = seq;
  a.seq = seq;
  const text = e.texts && e.texts[0] ? e.texts[0].text : "";
  setText($("now"), `#${md.segment_id} ${text}  seq ${seq}`);
  return a;
}

// DOM writes only when the text changes (each one costs a style and paint pass in the frame).
function setText(el, text, className) {
  if (el.textContent !== text) el.textContent = text;
  if (className !== undefined && el.className !== className) el.className = className;
}

function onTimeline(msg) {
  state.timeline = msg;
  plotsDirty = true;
  const ol = $("timeline");
  ol.replaceChildren();
  const segs = [...(msg.segments || [])];
  if (!segs.some((s) => s.segment_id === msg.current_segment_id))
    segs.unshift({ segment_id: msg.current_segment_id, text: msg.current_text, start_frame: null, end_frame: null });
  for (const s of segs) {
    const li = document.createElement("li");
    if (s.segment_id === msg.current_segment_id) li.className = "now";
    const f = document.createElement("span");
    f.className = "f";
    f.textContent = s.start_frame == null ? "playing" : `${s.start_frame}-${s.end_frame ?? "open"}`;
    li.append(f, `#${s.segment_id} ${s.text}${s.idle ? " (idle)" : ""}`);
    ol.append(li);
  }
}

function onJerk(msg) {
  state.jerk.push({ seq: msg.seq, mean: msg.mean_jerk, max: msg.max_jerk, limited: false });
  if (state.jerk.length > 500) state.jerk.shift();
  plotsDirty = true;
}

function onSafety(msg) {
  state.safety = msg;
  const last = state.jerk[state.jerk.length - 1];
  if (last && last.seq === msg.seq) last.limited = msg.limited;
  const bad = msg.estop || msg.limited || msg.state === "faulted";
  setText($("safety-text"),
          `safety: ${msg.state}` +
            (msg.robot ? `, motors ${msg.motors_enabled ? "on" : "off"}` : "") +
            (msg.estop ? ", E-STOP" : "") + (msg.hold ? ", hold" : "") + (msg.limited ? ", LIMITED" : ""),
          bad ? "bad" : "");
  plotsDirty = true;
}

function applyRobot() {
  if (!latest.robot) return false;
  const msg = JSON.parse(decoder.decode(latest.robot));
  latest.robot = null;
  const links = scene.setRobot(msg);
  const t0 = msg.transforms && msg.transforms[0];
  const t = t0 ? t0.timestamp.sec * 1e3 + t0.timestamp.nsec / 1e6 : NaN;
  state.robot = { updates: (state.robot ? state.robot.updates : 0) + 1, links, t_wall_ms: t };
  $("robot-toggle").hidden = false;
  return true;
}

// Channels decoded as they arrive (small, and every message counts for the plots).
const handlers = {
  "/motion/timeline": onTimeline,
  "/motion/jerk": onJerk,
  "/motion/safety": onSafety,
};
const FRAME_TOPICS = ["/motion/skeleton", "/motion/robot/transforms"];

function connect() {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/`;
  const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
  const bySub = new Map();
  const conn = $("conn");
  client.on("open", () => {
    state.connected = true;
    conn.textContent = "live";
    conn.className = "up";
  });
  client.on("serverInfo", (info) => {
    const fps = Number(info.metadata && info.metadata.fps);
    if (fps > 0) state.fps = fps;
  });
  client.on("advertise", (channels) => {
    for (const c of channels)
      if (handlers[c.topic] || FRAME_TOPICS.includes(c.topic)) bySub.set(client.subscribe(c.id), c.topic);
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const recv = wallMs();
    const topic = bySub.get(subscriptionId);
    if (topic === "/motion/skeleton") onSkeletonMessage(data, timestamp, recv);
    else if (topic === "/motion/robot/transforms") latest.robot = data;
    else if (topic) handlers[topic](JSON.parse(decoder.decode(data)), recv);
  });
  client.on("status", (s) => console.warn(`motiond: ${s.message}`));
  client.on("close", () => {
    state.connected = false;
    conn.textContent = "disconnected, retrying...";
    conn.className = "down";
    setTimeout(connect, 1000);
  });
}

// Commands: the same keys as a ZeroMQ request; the reply is shown as the daemon sent it.
async function send(op) {
  const body = { v: 1, op };
  if (op !== "stop") {
    body.text = $("text").value.trim() || $("text").placeholder;
    const s = $("seconds").value;
    if (s !== "") body.seconds = Number(s);
  }
  const reply = $("reply");
  let r;
  try {
    const res = await fetch("/api/command", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body),
    });
    r = await res.json();
  } catch (e) {
    r = { ok: false, error: { code: "network", message: String(e) } };
  }
  state.replies.push({ request: body, reply: r });
  showReply(r);
}

function showReply(r) {
  const reply = $("reply");
  const known = $("known");
  known.replaceChildren();
  if (r.ok) {
    reply.className = "reply ok";
    if (r.op === "stop") {
      reply.textContent = `stopping: segment #${r.segment_id} (idle) in ${fmt(r.starts_in_s)} s`;
    } else {
      const u = r.understood || {};
      reply.textContent =
        `${r.mode === "queue" ? "queued" : "now"}: #${r.segment_id} "${r.text}" starts in ` +
        `${fmt(r.starts_in_s)} s` + (r.seconds != null ? `, ${r.seconds} s` : ", until replaced") +
        (u.action ? `\naction: ${u.action}` : "") +
        (u.unknown_words && u.unknown_words.length ? `; unknown words: ${u.unknown_words.join(", ")}` : "");
    }
    return;
  }
  const e = r.error || {};
  reply.className = "reply err";
  reply.textContent = `${e.code || "error"}: ${e.message || ""}`;
  for (const a of e.known_actions || []) {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = a;
    b.onclick = () => ($("text").value = a);
    known.append(b);
  }
}

const fmt = (x) => (typeof x === "number" ? x.toFixed(2) : "?");

$("cmd").addEventListener("submit", (ev) => {
  ev.preventDefault();
  send("say");
});
$("queue").onclick = () => send("queue");
$("stop").onclick = () => send("stop");
$("show-robot").onchange = (ev) => {
  scene.showRobot = ev.target.checked;
  scene.robot.setVisible(scene.showRobot);
  scene.invalidate();
};

// Runs fn in a task after the current one (a MessageChannel message, not clamped like a timer):
// after a frame's callback, that is after the frame's commit, which with software compositing
// reads the WebGL image back and waits for the GPU process to finish it.
const afterFrameCh = new MessageChannel();
const afterFrameFns = [];
afterFrameCh.port1.onmessage = () => afterFrameFns.shift()();
function afterFrame(fn) {
  afterFrameFns.push(fn);
  afterFrameCh.port2.postMessage(0);
}

// The side panel's plots are redrawn at most this often (their data comes at the pose rate;
// 10 Hz is smooth for a scrolling plot and saves the frame a 2D raster pass most of the time).
const PLOTS_PERIOD_MS = 100;
let plotsDirty = true;
let lastPlotsMs = 0;

function frame() {
  requestAnimationFrame(frame);
  const t0 = wallMs();
  const a = applySkeleton();
  const robot = applyRobot();
  // Only a frame with something new (a pose, the robot, the camera moving) is drawn.
  const drew = scene.render(a !== null || robot);
  const t1 = wallMs();
  if (a) a.drawn_ms = t1; // reaches the screen once the frame's commit is done (state.frames)
  const plots = plotsDirty && t1 - lastPlotsMs >= PLOTS_PERIOD_MS;
  if (plots) {
    drawJerk($("jerk"), state.jerk);
    drawTimelineBar($("timeline-bar"), state.timeline, state.fps);
    plotsDirty = false;
    lastPlotsMs = t1;
  }
  if (!drew && !plots) return; // nothing changed: no frame to record
  const f = { start_ms: t0, render_ms: t1 - t0, plots_ms: wallMs() - t1, committed_ms: null };
  afterFrame(() => (f.committed_ms = wallMs()));
  state.frames.push(f);
  if (state.frames.length > 3000) state.frames.splice(0, 1000);
}

if (typeof PerformanceObserver !== "undefined" &&
    (PerformanceObserver.supportedEntryTypes || []).includes("longtask")) {
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) {
      state.longtasks.push({ start_ms: performance.timeOrigin + e.startTime, ms: e.duration });
      if (state.longtasks.length > 3000) state.longtasks.splice(0, 1000);
    }
  }).observe({ type: "longtask", buffered: true });
}
if (new URLSearchParams(location.search).has("probe")) {
  // Test-only: a second connection, from a worker, records when poses reach the browser.
  state.probe = { skeleton: [], timing: [] };
  startProbe(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/`, state.probe);
}

connect();
requestAnimationFrame(frame);

#!/usr/bin/env node
// Client of motiond's Foxglove WebSocket server written on the published protocol library
// (@foxglove/ws-protocol) and the `ws` WebSocket implementation, as Foxglove/Lichtblick would
// connect. Usage: foxglove_client.test.js URL OUT.json SECONDS [robot]
// With `robot` the daemon drives one and its channels must be advertised; without, they must not.
// Checks the channel list and schemas, subscribes to every channel, decodes the messages and
// writes what it received to OUT.json for compare.py (which checks them against the ZeroMQ
// stream, seq by seq). Also sends bad input on a second connection and checks the replies.
"use strict";
const fs = require("fs");
const assert = require("assert");
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const schemas = require("@foxglove/schemas/jsonschema");

const [url, outFile, secondsArg, mode] = process.argv.slice(2);
const withRobot = mode === "robot";
const seconds = Number(secondsArg || 4);
const decoder = new TextDecoder();

const EXPECTED = {
  "/motion/skeleton": "foxglove.SceneUpdate",
  "/motion/timeline": "flowmotion.Timeline",
  "/motion/safety": "flowmotion.Safety",
  "/motion/jerk": "flowmotion.Jerk",
  "/motion/timing": "flowmotion.PoseTiming",
  "/motion/publisher": "flowmotion.PublisherStats",
};
const ROBOT = {
  "/motion/robot/transforms": "foxglove.FrameTransforms",
  "/motion/robot/scene": "foxglove.SceneUpdate",
};
if (withRobot) Object.assign(EXPECTED, ROBOT);

// Type of a published schema node: its "type", or for an enum the type of its constants.
function typeOf(node) {
  if (node.type) return node.type;
  if (node.oneOf && node.oneOf.length) return Number.isInteger(node.oneOf[0].const) ? "integer" : typeof node.oneOf[0].const;
  return undefined;
}

// Checks every property of `ours` against `theirs` recursively; returns how many it checked.
function sameFields(ours, theirs, where) {
  assert.ok(theirs, `${where}: not in the published schema`);
  const t = typeOf(theirs);
  assert.strictEqual(ours.type, t, `${where}: type ${ours.type} vs published ${t}`);
  let n = 1;
  if (ours.type === "object") {
    for (const [k, v] of Object.entries(ours.properties || {}))
      n += sameFields(v, (theirs.properties || {})[k], `${where}.${k}`);
  } else if (ours.type === "array") {
    n += sameFields(ours.items, theirs.items, `${where}[]`);
  }
  return n;
}

function connect() {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  return { ws, client: new FoxgloveClient({ ws }) };
}

function withTimeout(promise, ms, what) {
  let t;
  return Promise.race([
    promise.finally(() => clearTimeout(t)),
    new Promise((_, rej) => (t = setTimeout(() => rej(new Error(`timeout: ${what}`)), ms))),
  ]);
}

async function record() {
  const { ws, client } = connect();
  const out = { serverInfo: null, channels: [], skeleton: [], jerk: [], timing: [], safety: [],
                timeline: [], publisher: [], robot_tf: [], robot_scene: [] };
  const bySub = new Map();
  const gotChannels = new Promise((resolve, reject) => {
    client.on("error", reject);
    client.on("serverInfo", (info) => (out.serverInfo = info));
    client.on("advertise", (channels) => resolve(channels));
  });
  const channels = await withTimeout(gotChannels, 10000, "advertise");
  assert.strictEqual(ws.protocol, "foxglove.websocket.v1");
  assert.ok(out.serverInfo, "serverInfo before advertise");
  assert.strictEqual(out.serverInfo.name, "motiond");
  for (const [topic, schemaName] of Object.entries(EXPECTED)) {
    const ch = channels.find((c) => c.topic === topic);
    assert.ok(ch, `channel ${topic} advertised`);
    assert.strictEqual(ch.schemaName, schemaName, topic);
    assert.strictEqual(ch.encoding, "json", topic);
    assert.strictEqual(ch.schemaEncoding, "jsonschema", topic);
    const schema = JSON.parse(ch.schema);
    assert.strictEqual(schema.type, "object", `${topic} schema`);
  }
  // The skeleton's schema is our own text; every field it declares must exist with the same
  // type in the published foxglove.SceneUpdate, or Foxglove's 3D panel would misread it.
  const sk = channels.find((c) => c.topic === "/motion/skeleton");
  const fields = sameFields(JSON.parse(sk.schema), schemas.SceneUpdate, "SceneUpdate");
  assert.ok(fields >= 40, `only ${fields} schema fields checked`);
  if (withRobot) {
    const tf = channels.find((c) => c.topic === "/motion/robot/transforms");
    const n = sameFields(JSON.parse(tf.schema), schemas.FrameTransforms, "FrameTransforms");
    assert.ok(n >= 15, `only ${n} FrameTransforms schema fields checked`);
    const rs = channels.find((c) => c.topic === "/motion/robot/scene");
    sameFields(JSON.parse(rs.schema), schemas.SceneUpdate, "SceneUpdate (robot)");
  } else {
    for (const topic of Object.keys(ROBOT))
      assert.ok(!channels.some((c) => c.topic === topic), `${topic} advertised without a robot`);
  }
  out.channels = channels.map((c) => ({ id: c.id, topic: c.topic, schemaName: c.schemaName }));

  const key = { "/motion/skeleton": "skeleton", "/motion/jerk": "jerk", "/motion/timing": "timing",
                "/motion/safety": "safety", "/motion/timeline": "timeline",
                "/motion/publisher": "publisher", "/motion/robot/transforms": "robot_tf",
                "/motion/robot/scene": "robot_scene" };
  for (const c of channels) bySub.set(client.subscribe(c.id), key[c.topic]);
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const k = bySub.get(subscriptionId);
    assert.ok(k, `message for unknown subscription ${subscriptionId}`);
    const msg = JSON.parse(decoder.decode(data));
    out[k].push({ timestamp: timestamp.toString(), msg });
  });
  const statuses = [];
  client.on("status", (s) => statuses.push(s));
  await new Promise((r) => setTimeout(r, seconds * 1000));
  client.close();
  assert.deepStrictEqual(statuses, [], "no status (error) messages on a well-behaved connection");
  return out;
}

// Bad input on its own connection: each gets a status message, the connection stays usable.
async function badInput() {
  const { ws, client } = connect();
  const statuses = [];
  client.on("status", (s) => statuses.push(s));
  await withTimeout(new Promise((res) => client.on("advertise", res)), 10000, "advertise (bad)");
  ws.send("{not json");
  ws.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: [12345] }));
  ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 999 }] }));
  ws.send(JSON.stringify({ op: "getParameters", parameterNames: [] }));
  await withTimeout(
    (async () => { while (statuses.length < 4) await new Promise((r) => setTimeout(r, 20)); })(),
    5000, "four status replies");
  const msgs = statuses.map((s) => s.message);
  assert.match(msgs[0], /malformed JSON/);
  assert.match(msgs[1], /unknown subscription id 12345/);
  assert.match(msgs[2], /unknown channel id 999/);
  assert.match(msgs[3], /"getParameters" is not supported/);
  assert.deepStrictEqual(statuses.map((s) => s.level), [2, 1, 1, 2]);
  // A frame over the server's limit (64 KiB) closes the connection with 1009.
  const closed = new Promise((res) => ws.on("close", (code) => res(code)));
  ws.send("x".repeat(200 * 1024));
  assert.strictEqual(await withTimeout(closed, 5000, "close after a huge frame"), 1009);
  return msgs;
}

(async () => {
  const out = await record();
  out.bad_input = await badInput();
  fs.writeFileSync(outFile, JSON.stringify(out));
  console.log(`foxglove client: ${out.channels.length} channels, ${out.skeleton.length} scene ` +
              `updates, ${out.jerk.length} jerk, ${out.timing.length} timing, ` +
              `${out.safety.length} safety, ${out.timeline.length} timeline, ` +
              `${out.robot_tf.length} robot transforms, ${out.robot_scene.length} robot scene, ` +
              `${out.publisher.length} publisher messages; bad input answered: ${out.bad_input.length}`);
})().catch((e) => {
  console.error(`foxglove client FAILED: ${e.stack || e}`);
  process.exit(1);
});

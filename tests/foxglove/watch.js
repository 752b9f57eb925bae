#!/usr/bin/env node
// A Foxglove client that subscribes to every channel for SECONDS and prints what it received
// (one JSON line): the load a Foxglove/Lichtblick user puts on motiond, for the jitter bench.
// Usage: watch.js URL SECONDS
"use strict";
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");

const [url, secondsArg] = process.argv.slice(2);
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const topics = new Map();
const counts = {};
let bytes = 0;
client.on("error", (e) => {
  console.error(`watch: ${e}`);
  process.exit(1);
});
client.on("advertise", (channels) => {
  for (const c of channels) topics.set(client.subscribe(c.id), c.topic);
});
client.on("message", ({ subscriptionId, data }) => {
  const t = topics.get(subscriptionId);
  counts[t] = (counts[t] || 0) + 1;
  bytes += data.byteLength;
});
setTimeout(() => {
  console.log(JSON.stringify({ counts, bytes }));
  client.close();
  process.exit(0);
}, Number(secondsArg) * 1000);

#!/usr/bin/env node
// Connects to a running session's live view with Foxglove's own WebSocket client
// (@foxglove/ws-protocol's FoxgloveClient over `ws`), as Foxglove does, and counts messages:
//
//   node live.mjs ws://127.0.0.1:8765 [--topics /scene,/controller/status] [--min 100]
//                 [--timeout 60]
//
// It retries the connection until the server is up; subscribes to the topics; checks that
// each advertised channel's jsonschema is accepted by Foxglove's importer (importer.mjs),
// and that every message received deserialises and validates (ajv) against that schema
// with increasing timestamps per topic. Exits 0 (printing one JSON line: the counts, and the
// rate of each topic in messages per second of log time) once every topic has at least
// `--min` messages; 1 on an error or at the timeout. On SIGTERM it prints the same line and
// exits 0 unless something was wrong.

import { createRequire } from "node:module";
import WebSocket from "ws";
import Ajv from "ajv";
import { loadImporter } from "./importer.mjs";

const { FoxgloveClient } = createRequire(import.meta.url)("@foxglove/ws-protocol");

const args = process.argv.slice(2);
const url = args.find((a) => a.startsWith("ws://"));
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 && i + 1 < args.length ? args[i + 1] : dflt;
};
if (!url) {
  console.error("usage: node live.mjs ws://HOST:PORT [--topics A,B] [--min N] [--timeout S]");
  process.exit(2);
}
const topics = opt("--topics", "/scene,/controller/status").split(",");
const min = Number(opt("--min", "100"));
const timeoutS = Number(opt("--timeout", "60"));

const importer = loadImporter();
const ajv = new Ajv({ strict: false, allErrors: true });
const counts = Object.fromEntries(topics.map((t) => [t, 0]));
const subs = new Map(); // subscription id -> { topic, parsed, validate, last }
const errors = [];
let connects = 0;

// Per topic: the first and last log time received (ns), for the rate served.
const times = {};
function finish(ok) {
  // Messages per second of log time, per topic (null with fewer than two).
  const rates = Object.fromEntries(
    topics.map((t) => {
      const x = times[t];
      const span = x ? Number(x.last - x.first) / 1e9 : 0;
      return [t, counts[t] > 1 && span > 0 ? (counts[t] - 1) / span : null];
    }),
  );
  console.log(JSON.stringify({ url, ok, counts, rates, connects, errors: errors.slice(0, 20) }));
  process.exit(ok ? 0 : 1);
}
setTimeout(() => {
  errors.push(`timeout after ${timeoutS} s`);
  finish(false);
}, timeoutS * 1000);
// Stopped from outside (a measurement that keeps the client for a whole run): report what
// arrived; ok if nothing was wrong.
process.on("SIGTERM", () => finish(errors.length === 0));

function connect() {
  // The SDK's server speaks the protocol as `foxglove.sdk.v1` (the same messages as
  // FoxgloveClient's `foxglove.websocket.v1`, with inline schemas); offer both.
  const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  let opened = false;
  client.on("open", () => {
    opened = true;
    connects += 1;
  });
  client.on("error", () => {});
  client.on("close", () => {
    // Before the server is up: try again. After: the session ended.
    if (!opened) setTimeout(connect, 200);
    else if (!topics.every((t) => counts[t] >= min)) {
      errors.push("the server closed the connection before enough messages arrived");
      finish(false);
    }
  });
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      if (!topics.includes(ch.topic)) continue;
      const schema = { name: ch.schemaName, encoding: ch.schemaEncoding ?? "jsonschema", data: new TextEncoder().encode(ch.schema) };
      let parsed;
      try {
        parsed = importer.parseChannel({ messageEncoding: ch.encoding, schema });
      } catch (e) {
        errors.push(`${ch.topic}: Foxglove's importer rejects the schema: ${e.message}`);
        finish(false);
      }
      const validate = ajv.compile(JSON.parse(ch.schema));
      subs.set(client.subscribe(ch.id), { topic: ch.topic, parsed, validate, last: -1n });
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const s = subs.get(subscriptionId);
    if (!s) return;
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    let body;
    try {
      body = s.parsed.deserialize(bytes);
    } catch (e) {
      errors.push(`${s.topic}: does not deserialise: ${e.message}`);
      finish(false);
    }
    if (!s.validate(body)) {
      errors.push(`${s.topic}: invalid: ${ajv.errorsText(s.validate.errors)}`);
      finish(false);
    }
    if (timestamp <= s.last) {
      errors.push(`${s.topic}: timestamp ${timestamp} does not increase from ${s.last}`);
      finish(false);
    }
    s.last = timestamp;
    times[s.topic] ??= { first: timestamp, last: timestamp };
    times[s.topic].last = timestamp;
    counts[s.topic] += 1;
    if (topics.every((t) => counts[t] >= min)) {
      client.close();
      finish(true);
    }
  });
}
connect();

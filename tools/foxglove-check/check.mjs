#!/usr/bin/env node
// Checks cdpr session logs with Foxglove's own libraries, as Foxglove would load them:
//
//   node check.mjs [--layout LAYOUT.json] LOG.mcap...
//
// For each log: it opens with @mcap/core's indexed reader (zstd through @mcap/support);
// the summary, the statistics (matching what was read), the chunk index (no empty chunk)
// and the `cdpr.session` metadata (with the UTC start) are present; every channel's
// jsonschema is accepted by Foxglove's JSON-schema importer (importer.mjs); a `foxglove.*`
// schema is exactly the one of @foxglove/schemas; every message deserialises as Foxglove
// does and validates (ajv) against its channel's schema and, for `foxglove.*`, against
// @foxglove/schemas; log times increase per channel in file order and equal the start plus
// the message's simulated time `t`; every /plant/sensors message has one measured tension
// per cable. With --layout, every Plot path of the Foxglove layout resolves to a number
// field of what Foxglove imported, and a 3-D panel shows /scene. Prints one JSON line per
// log; exits 1 on any failure.

import { open, readFile } from "node:fs/promises";
import { isDeepStrictEqual } from "node:util";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { createRequire } from "node:module";
import Ajv from "ajv";

const foxgloveSchemas = createRequire(import.meta.url)("@foxglove/schemas/jsonschema");
import { loadImporter } from "./importer.mjs";

/** Topics every session log has. */
const TOPICS = [
  "/plant/sensors",
  "/plant/truth",
  "/controller/command",
  "/controller/status",
  "/hmi/target",
  "/scene",
  "/tf",
];
const MAX_LISTED = 20;

const importer = loadImporter();
const decompressHandlers = await loadDecompressHandlers();

function fileReadable(handle) {
  return {
    size: async () => BigInt((await handle.stat()).size),
    read: async (offset, size) => {
      const buf = new Uint8Array(Number(size));
      const { bytesRead } = await handle.read(buf, 0, buf.length, Number(offset));
      if (bytesRead !== buf.length) throw new Error(`short read at ${offset}`);
      return buf;
    },
  };
}

async function checkLog(path) {
  const errors = [];
  let errorCount = 0;
  const fail = (msg) => {
    errorCount += 1;
    if (errors.length < MAX_LISTED) errors.push(msg);
  };
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: fileReadable(handle),
      decompressHandlers,
    });
    // Metadata: the session's description with its UTC start.
    let start;
    const meta = {};
    for await (const m of reader.readMetadata()) meta[m.name] = m.metadata;
    const session = meta["cdpr.session"];
    if (!session) {
      fail("no cdpr.session metadata record");
    } else {
      const ns = session.get("start_ns");
      const text = session.get("start_time");
      if (ns == undefined || text == undefined) {
        fail("cdpr.session metadata has no start_ns / start_time");
      } else {
        start = BigInt(ns);
        const parsed = BigInt(Date.parse(text)) * 1000000n;
        if (Number.isNaN(Date.parse(text)) || parsed / 1000000000n !== start / 1000000000n) {
          fail(`start_time ${text} does not match start_ns ${ns}`);
        }
      }
    }
    if (!meta["cdpr.logger"]) fail("no cdpr.logger metadata record");
    if (!reader.statistics) fail("no statistics record in the summary");
    if (reader.chunkIndexes.length === 0) fail("no chunk index in the summary");
    for (const ci of reader.chunkIndexes) {
      if (ci.messageIndexOffsets.size === 0) {
        fail(`empty chunk at offset ${ci.chunkStartOffset}`);
      }
    }
    // Channels: Foxglove's importer, the official schemas, ajv validators.
    const ajv = new Ajv({ strict: false, allErrors: true });
    const channels = new Map();
    for (const [id, ch] of reader.channelsById) {
      const schema = reader.schemasById.get(ch.schemaId);
      const c = { topic: ch.topic, schemaName: schema?.name, count: 0, last: -1n, validators: [], parsed: undefined };
      channels.set(id, c);
      if (!schema) {
        fail(`${ch.topic}: no schema`);
        continue;
      }
      try {
        c.parsed = importer.parseChannel({ messageEncoding: ch.messageEncoding, schema });
      } catch (e) {
        fail(`${ch.topic}: Foxglove's importer rejects the schema ${schema.name}: ${e.message}`);
      }
      let json;
      try {
        json = JSON.parse(new TextDecoder().decode(schema.data));
        c.validators.push(["channel schema", ajv.compile(json)]);
      } catch (e) {
        fail(`${ch.topic}: the schema does not compile: ${e.message}`);
      }
      if (schema.name.startsWith("foxglove.")) {
        const official = foxgloveSchemas[schema.name.slice("foxglove.".length)];
        if (!official) {
          fail(`${ch.topic}: @foxglove/schemas has no ${schema.name}`);
        } else {
          if (!isDeepStrictEqual(json, official)) {
            fail(`${ch.topic}: the schema ${schema.name} differs from @foxglove/schemas`);
          }
          c.validators.push(["@foxglove/schemas", ajv.compile(official)]);
        }
      }
    }
    // Every message, through the indexed reader.
    let read = 0;
    for await (const m of reader.readMessages()) {
      read += 1;
      const c = channels.get(m.channelId);
      if (!c) {
        fail(`message on unknown channel ${m.channelId}`);
        continue;
      }
      c.count += 1;
      let body;
      try {
        body = c.parsed ? c.parsed.deserialize(m.data) : JSON.parse(new TextDecoder().decode(m.data));
      } catch (e) {
        fail(`${c.topic} at ${m.logTime}: does not deserialise: ${e.message}`);
        continue;
      }
      for (const [what, validate] of c.validators) {
        if (!validate(body)) {
          fail(`${c.topic} at ${m.logTime}: invalid against the ${what}: ${ajv.errorsText(validate.errors)}`);
        }
      }
      if (c.topic === "/plant/sensors") {
        const n = Array.isArray(body.encoder_counts) ? body.encoder_counts.length : 0;
        if (!Array.isArray(body.tension) || body.tension.length !== n || n === 0) {
          fail(`/plant/sensors at ${m.logTime}: ${body.tension?.length ?? 0} tensions for ${n} cables (no tension sensors logged)`);
        }
      }
      if (start != undefined) {
        if (m.logTime < start) fail(`${c.topic}: log time ${m.logTime} before the start ${start}`);
        if (typeof body.t === "number") {
          const want = start + BigInt(Math.round(body.t * 1e9));
          const d = m.logTime > want ? m.logTime - want : want - m.logTime;
          if (d > 1000n) fail(`${c.topic}: log time ${m.logTime} is not start + t = ${want}`);
        }
      }
    }
    // File order: log times increase per channel.
    const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    stream.append(await readFile(path));
    const last = new Map();
    let streamed = 0;
    for (let rec; (rec = stream.nextRecord()); ) {
      if (rec.type !== "Message") continue;
      streamed += 1;
      const prev = last.get(rec.channelId);
      if (prev != undefined && rec.logTime <= prev) {
        const topic = channels.get(rec.channelId)?.topic ?? rec.channelId;
        fail(`${topic}: log time ${rec.logTime} does not increase from ${prev} (file order)`);
      }
      last.set(rec.channelId, rec.logTime);
    }
    if (!stream.done()) fail("the file does not read to its end (truncated?)");
    if (streamed !== read) fail(`file order holds ${streamed} messages, the index ${read}`);
    const stats = reader.statistics;
    if (stats && stats.messageCount !== BigInt(read)) {
      fail(`the statistics count ${stats.messageCount} messages, ${read} were read`);
    }
    const counts = {};
    for (const [id, c] of channels) {
      counts[c.topic] = c.count;
      const s = stats?.channelMessageCounts.get(id);
      if (stats && s !== BigInt(c.count)) {
        fail(`${c.topic}: the statistics count ${s}, ${c.count} were read`);
      }
    }
    for (const t of TOPICS) {
      if (!counts[t]) fail(`${t}: no messages`);
    }
    // The layout's plots: every path resolves in what Foxglove imported.
    let plotted = 0;
    for (const [id, panel] of Object.entries(layout?.configById ?? {})) {
      if (!id.startsWith("Plot!")) continue;
      for (const { value } of panel.paths ?? []) {
        plotted += 1;
        const e = resolvePath(value, channels);
        if (e) fail(`layout ${id}: ${e}`);
      }
    }
    if (layout && !Object.values(layout.configById ?? {}).some((p) => p.topics?.["/scene"]?.visible)) {
      fail("layout: no 3-D panel shows /scene");
    }
    return {
      log: path,
      ok: errorCount === 0,
      device: session?.get("device"),
      start_time: session?.get("start_time"),
      importer: importer.source,
      messages: read,
      chunks: reader.chunkIndexes.length,
      layout_paths: plotted,
      topics: counts,
      error_count: errorCount,
      errors,
    };
  } finally {
    await handle.close();
  }
}

/** Resolves a Plot panel's message path (`/topic.field[i].sub`) against the datatypes
 * Foxglove's importer made of the channel's schema; returns an error or undefined. */
function resolvePath(path, channels) {
  const c = [...channels.values()]
    .filter((ch) => path.startsWith(`${ch.topic}.`))
    .sort((a, b) => b.topic.length - a.topic.length)[0];
  if (!c) return `no channel for ${path}`;
  if (!c.parsed) return `${c.topic}: Foxglove did not import its schema`;
  let type = c.schemaName;
  const parts = path.slice(c.topic.length + 1).split(".");
  for (const [i, part] of parts.entries()) {
    const m = /^([A-Za-z_][A-Za-z0-9_]*)(\[\d+\])?$/.exec(part);
    if (!m) return `${path}: cannot read \`${part}\``;
    const def = c.parsed.datatypes.get(type)?.definitions.find((d) => d.name === m[1]);
    if (!def) return `${path}: ${type} has no field ${m[1]}`;
    if (Boolean(m[2]) !== Boolean(def.isArray)) return `${path}: ${m[1]} is ${def.isArray ? "" : "not "}an array`;
    const last = i === parts.length - 1;
    if (last && def.isComplex) return `${path}: ${m[1]} is not a number`;
    if (!last && !def.isComplex) return `${path}: ${m[1]} has no fields`;
    type = def.type;
  }
  return undefined;
}

let layout;
const argv = process.argv.slice(2);
const li = argv.indexOf("--layout");
if (li >= 0) {
  layout = JSON.parse(await readFile(argv[li + 1], "utf8"));
  argv.splice(li, 2);
}
const paths = argv;
if (paths.length === 0) {
  console.error("usage: node check.mjs [--layout LAYOUT.json] LOG.mcap...");
  process.exit(2);
}
let ok = true;
for (const p of paths) {
  let r;
  try {
    r = await checkLog(p);
  } catch (e) {
    r = { log: p, ok: false, error_count: 1, errors: [`cannot read: ${e.message}`] };
  }
  ok &&= r.ok;
  console.log(JSON.stringify(r));
}
process.exit(ok ? 0 : 1);

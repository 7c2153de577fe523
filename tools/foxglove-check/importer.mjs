// Foxglove's own channel importer: `parseChannel` and `parseJsonSchema` of Foxglove Studio
// (its `mcap-support` package, MPL-2.0). Studio turns a channel's jsonschema into the
// datatypes of its panels with this code, and drops a topic it throws on ("Error in topic
// …"). The code is not published as a package of its own; the npm package
// `@foxglove/studio-base` ships it inside a webpack chunk. This module finds that chunk,
// takes the two functions' source text unchanged and evaluates it with its one dependency
// (`@protobufjs/base64`). Only the json branch of `parseChannel` can run here: the other
// message encodings' dependencies are not provided (they throw ReferenceError if reached).

import { readFileSync, readdirSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import vm from "node:vm";

const require = createRequire(import.meta.url);

const MODULE = ";// CONCATENATED MODULE: ../mcap-support/src/";

/** The text of one concatenated module, up to the next module boundary. */
function moduleText(chunk, name) {
  const start = chunk.indexOf(`${MODULE}${name}`);
  if (start < 0) {
    throw new Error(`@foxglove/studio-base: no module ${name} in its chunk`);
  }
  const rest = chunk.slice(start + MODULE.length + name.length);
  const ends = ["\n;// CONCATENATED MODULE:", "\n// EXTERNAL MODULE:"]
    .map((m) => rest.indexOf(m))
    .filter((i) => i >= 0);
  return rest.slice(0, Math.min(...ends));
}

/** Loads Studio's importer; returns `{ parseChannel, parseJsonSchema, source }`. */
export function loadImporter() {
  const pkg = require.resolve("@foxglove/studio-base/package.json");
  const assets = join(dirname(pkg), "assets");
  const version = JSON.parse(readFileSync(pkg, "utf8")).version;
  for (const file of readdirSync(assets).filter((f) => f.endsWith(".js") && f !== "index.js")) {
    const chunk = readFileSync(join(assets, file), "utf8");
    if (!chunk.includes(`${MODULE}parseChannel.ts`)) continue;
    const code =
      moduleText(chunk, "parseJsonSchema.ts") +
      "\n" +
      moduleText(chunk, "parseChannel.ts") +
      "\n;({ parseChannel, parseJsonSchema });";
    const context = vm.createContext({
      base64: require("@protobufjs/base64"),
      TextDecoder,
      Error,
      JSON,
      Map,
      Object,
      Array,
      Uint8Array,
    });
    const fns = vm.runInContext(code, context, { filename: join(assets, file) });
    return { ...fns, source: `@foxglove/studio-base@${version} assets/${file}` };
  }
  throw new Error("@foxglove/studio-base: no chunk holds mcap-support/src/parseChannel.ts");
}

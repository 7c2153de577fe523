#!/usr/bin/env node
// Writes the `foxglove.*` JSON schemas that the session logger embeds, exactly as
// @foxglove/schemas (MIT) ships them, into crates/hil/src/foxglove/.
//   node vendor.mjs
import { writeFileSync } from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const schemas = require("@foxglove/schemas/jsonschema");
const { version } = require("@foxglove/schemas/package.json");
const dir = new URL("../../crates/hil/src/foxglove/", import.meta.url);
for (const name of ["SceneUpdate", "FrameTransforms"]) {
  writeFileSync(new URL(`${name}.json`, dir), JSON.stringify(schemas[name], null, 2) + "\n");
}
console.log(`vendored @foxglove/schemas@${version}`);

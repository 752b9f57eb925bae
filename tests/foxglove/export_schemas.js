#!/usr/bin/env node
// Writes the Foxglove JSON schemas motiond advertises (transports/foxglove/schemas/) from the
// published @foxglove/schemas package pinned in package-lock.json. Run after `npm ci` when the
// pin changes; foxglove_client.test.js checks that the daemon advertises exactly these.
"use strict";
const fs = require("fs");
const path = require("path");
const schemas = require("@foxglove/schemas/jsonschema");
const out = path.join(__dirname, "..", "..", "transports", "foxglove", "schemas");
fs.mkdirSync(out, { recursive: true });
for (const name of ["SceneUpdate", "FrameTransforms"]) {
  const file = path.join(out, `foxglove.${name}.json`);
  fs.writeFileSync(file, JSON.stringify(schemas[name], null, 2) + "\n");
  console.log(`wrote ${file}`);
}

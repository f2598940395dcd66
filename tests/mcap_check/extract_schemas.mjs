#!/usr/bin/env node
// Writes the JSON Schemas of the Foxglove message types AHead records, taken from the
// pinned @foxglove/schemas, as C++ string constants (firmware_like/foxglove_schemas.inc):
//
//   node extract_schemas.mjs ../../firmware_like/foxglove_schemas.inc
//
// One `inline constexpr std::string_view kFoxglove<Name>Schema = R"json(...)json";` per
// schema, compact JSON. The file is included textually, at namespace scope, after
// <string_view>. Setup: `npm ci` in this directory.
import { writeFile } from "node:fs/promises";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const schemas = require("@foxglove/schemas/jsonschema");
const { version } = require("@foxglove/schemas/package.json");

const NAMES = ["FrameTransforms", "Odometry", "RawImage", "CompressedImage", "SceneUpdate", "Grid"];

if (process.argv.length !== 3) {
  console.error("usage: node extract_schemas.mjs OUT_FILE");
  process.exit(2);
}
const out = process.argv[2];

// A raw string ends at the first )DELIM": pick a delimiter the JSON does not contain.
function rawString(text) {
  for (let i = 0; ; ++i) {
    const delimiter = i === 0 ? "json" : `json${i}`;
    if (!text.includes(`)${delimiter}"`)) return `R"${delimiter}(${text})${delimiter}"`;
  }
}

const lines = [
  `// Generated from @foxglove/schemas ${version} (MIT licence, Foxglove) by`,
  "// tests/mcap_check/extract_schemas.mjs; do not edit. Regenerate after changing the version",
  "// in tests/mcap_check/package.json. JSON Schemas (MCAP schema encoding \"jsonschema\") of the",
  "// Foxglove messages AHead records with message encoding \"json\"; each is the schema of the",
  "// MCAP Schema record named \"foxglove.<Name>\". Include at namespace scope, after <string_view>.",
  "",
];
for (const name of NAMES) {
  const schema = schemas[name];
  if (schema === undefined) throw new Error(`@foxglove/schemas ${version} has no JSON Schema '${name}'`);
  if (schema.title !== `foxglove.${name}`) throw new Error(`${name}: title is '${schema.title}'`);
  lines.push(`inline constexpr std::string_view kFoxglove${name}Schema = ${rawString(JSON.stringify(schema))};`);
}
await writeFile(out, `${lines.join("\n")}\n`);
console.log(`${out}: ${NAMES.length} schemas from @foxglove/schemas ${version}`);

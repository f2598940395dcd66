#!/usr/bin/env node
// An independent check of an MCAP file written by AHead (firmware_like/mcap.cpp): the file
// is opened with @mcap/core's McapIndexedReader, i.e. through its footer, summary, chunk
// and message indexes and CRCs, as Foxglove's tools read it. Every message is read and
// counted per channel and checked against the summary's Statistics. On "json" channels
// every message must parse, and a sample (the first N and the last) is validated with Ajv:
// schemas named "foxglove.X" against @foxglove/schemas' own JSON Schema X (not the copy in
// the file: the point is a check independent of the writer), other "jsonschema" schemas
// against the schema embedded in the file.
//
//   node check_mcap.mjs FILE [--expect-topic TOPIC]... [--sample N]
//
// Prints a JSON report {channels: [{topic, schema, encoding, messages}], messages,
// duration_ns, validated, errors} to stdout; errors also go to stderr. Exit status: 0 ok,
// 1 errors, 2 usage. Setup: `npm ci` in this directory (node >= 18).
import { open } from "node:fs/promises";
import { createRequire } from "node:module";

import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import Ajv from "ajv";
import Ajv2019 from "ajv/dist/2019.js";
import Ajv2020 from "ajv/dist/2020.js";
import addFormats from "ajv-formats";

const require = createRequire(import.meta.url);
const foxgloveSchemas = require("@foxglove/schemas/jsonschema"); // CommonJS, no "exports" map

const USAGE = "usage: node check_mcap.mjs FILE [--expect-topic TOPIC]... [--sample N]";
const MAX_ERRORS_PER_CHANNEL = 10; // a broken channel should not bury the rest of the report

function parseArgs(argv) {
  const args = { file: undefined, expectTopics: [], sample: 20 };
  for (let i = 0; i < argv.length; ++i) {
    const arg = argv[i];
    if (arg === "--expect-topic" || arg === "--sample") {
      const value = argv[++i];
      if (value === undefined) throw new Error(`${arg} needs a value`);
      if (arg === "--expect-topic") {
        args.expectTopics.push(value);
      } else {
        if (!/^\d+$/.test(value)) throw new Error(`--sample takes a count, not '${value}'`);
        args.sample = Number(value);
      }
    } else if (arg.startsWith("-")) {
      throw new Error(`unknown option '${arg}'`);
    } else if (args.file === undefined) {
      args.file = arg;
    } else {
      throw new Error(`one FILE only ('${args.file}', then '${arg}')`);
    }
  }
  if (args.file === undefined) throw new Error("FILE missing");
  return args;
}

// McapIndexedReader's IReadable over a file handle.
function readableOf(handle) {
  return {
    async size() {
      return BigInt((await handle.stat()).size);
    },
    async read(offset, length) {
      const buffer = new Uint8Array(Number(length));
      const { bytesRead } = await handle.read(buffer, 0, buffer.length, Number(offset));
      if (bytesRead !== buffer.length) {
        throw new Error(`short read: ${bytesRead} of ${length} bytes at offset ${offset}`);
      }
      return buffer;
    },
  };
}

// One Ajv per JSON Schema dialect; strict, so a keyword Ajv does not know fails the
// compile instead of being silently ignored (the pinned Foxglove schemas pass).
const ajvByDialect = new Map();
function compileSchema(schema) {
  const dialect = String(schema.$schema ?? "");
  const AjvClass = dialect.includes("2020-12") ? Ajv2020 : dialect.includes("2019-09") ? Ajv2019 : Ajv;
  if (!ajvByDialect.has(AjvClass)) {
    const ajv = new AjvClass({ strict: true, allErrors: true });
    addFormats(ajv);
    ajvByDialect.set(AjvClass, ajv);
  }
  return ajvByDialect.get(AjvClass).compile(schema);
}

// The validator for a json channel's messages, or undefined when its schema gives none.
function validatorFor(schema) {
  if (schema === undefined) return undefined;
  if (schema.name.startsWith("foxglove.")) {
    const name = schema.name.slice("foxglove.".length);
    const packaged = foxgloveSchemas[name];
    if (packaged === undefined) throw new Error(`@foxglove/schemas has no JSON Schema '${name}'`);
    return compileSchema(packaged);
  }
  if (schema.encoding === "jsonschema") {
    return compileSchema(JSON.parse(new TextDecoder("utf-8", { fatal: true }).decode(schema.data)));
  }
  return undefined;
}

// Fills report; throws on what stops the read (no index, a bad CRC, ...), leaving what
// was counted up to there.
async function check({ file, expectTopics, sample }, report) {
  const handle = await open(file, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: readableOf(handle),
      decompressHandlers: await loadDecompressHandlers(),
    });

    const channels = new Map(); // id -> per-channel state
    for (const channel of [...reader.channelsById.values()].sort((a, b) => a.id - b.id)) {
      const schema = reader.schemasById.get(channel.schemaId);
      const entry = {
        topic: channel.topic,
        schema: schema?.name ?? "",
        encoding: channel.messageEncoding,
        messages: 0,
      };
      report.channels.push(entry);
      const state = { entry, validate: undefined, errors: 0, last: undefined };
      channels.set(channel.id, state);
      if (channel.messageEncoding !== "json") continue;
      try {
        state.validate = validatorFor(schema);
      } catch (error) {
        report.errors.push(`${channel.topic}: schema '${entry.schema}': ${error.message}`);
      }
    }

    const complain = (state, what) => {
      if (++state.errors <= MAX_ERRORS_PER_CHANNEL) report.errors.push(`${state.entry.topic}: ${what}`);
    };
    const validate = (state, message) => {
      ++report.validated;
      if (!state.validate(message.json)) {
        complain(state, `message ${message.index} (log time ${message.logTime}): ${compactErrors(state.validate.errors)}`);
      }
    };

    const decoder = new TextDecoder("utf-8", { fatal: true });
    let startTime, endTime;
    for await (const message of reader.readMessages()) {
      const state = channels.get(message.channelId);
      if (state === undefined) {
        report.errors.push(`message on channel ${message.channelId}, which the summary does not list`);
        continue;
      }
      const index = state.entry.messages++;
      ++report.messages;
      if (startTime === undefined || message.logTime < startTime) startTime = message.logTime;
      if (endTime === undefined || message.logTime > endTime) endTime = message.logTime;
      if (state.entry.encoding !== "json") continue;
      let json;
      try {
        json = JSON.parse(decoder.decode(message.data));
      } catch (error) {
        complain(state, `message ${index} (log time ${message.logTime}): not JSON: ${error.message}`);
        continue;
      }
      const parsed = { index, logTime: message.logTime, json };
      if (state.validate === undefined) continue;
      if (index < sample) {
        validate(state, parsed);
      } else {
        state.last = parsed; // validated at the end, once it is known to be the last
      }
    }
    for (const state of channels.values()) {
      if (state.last !== undefined) validate(state, state.last);
      if (state.errors > MAX_ERRORS_PER_CHANNEL) {
        report.errors.push(`${state.entry.topic}: ${state.errors - MAX_ERRORS_PER_CHANNEL} more errors`);
      }
    }
    report.duration_ns = startTime === undefined ? 0 : Number(endTime - startTime);

    // The writer's Statistics must agree with what was read.
    const stats = reader.statistics;
    if (stats === undefined) {
      report.errors.push("the summary has no Statistics record");
    } else {
      if (stats.messageCount !== BigInt(report.messages)) {
        report.errors.push(`Statistics count ${stats.messageCount} messages, the file holds ${report.messages}`);
      }
      for (const [id, state] of channels) {
        const counted = stats.channelMessageCounts.get(id) ?? 0n;
        if (counted !== BigInt(state.entry.messages)) {
          report.errors.push(
            `${state.entry.topic}: Statistics count ${counted} messages, the file holds ${state.entry.messages}`,
          );
        }
      }
      if (report.messages > 0 && (stats.messageStartTime !== startTime || stats.messageEndTime !== endTime)) {
        report.errors.push(
          `Statistics time range ${stats.messageStartTime}..${stats.messageEndTime}, the messages' ${startTime}..${endTime}`,
        );
      }
    }

    for (const topic of expectTopics) {
      const found = report.channels.filter((c) => c.topic === topic);
      if (found.length === 0) {
        report.errors.push(`expected topic '${topic}' is missing`);
      } else if (found.every((c) => c.messages === 0)) {
        report.errors.push(`expected topic '${topic}' has no messages`);
      }
    }
  } finally {
    await handle.close();
  }
}

function compactErrors(errors) {
  return (errors ?? []).map((e) => `${e.instancePath || "/"} ${e.message}`).join("; ");
}

let args;
try {
  args = parseArgs(process.argv.slice(2));
} catch (error) {
  console.error(`check_mcap: ${error.message}\n${USAGE}`);
  process.exit(2);
}
const report = { channels: [], messages: 0, duration_ns: 0, validated: 0, errors: [] };
try {
  await check(args, report);
} catch (error) {
  report.errors.push(`${args.file}: ${error.message}`);
}
console.log(JSON.stringify(report, null, 2));
for (const error of report.errors) console.error(`check_mcap: ${error}`);
process.exitCode = report.errors.length > 0 ? 1 : 0;

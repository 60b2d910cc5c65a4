// Reads an hcas bag the way Foxglove does: @mcap/core's indexed reader (summary, chunk
// and message indexes; zstd chunks through @foxglove/wasm-zstd), each ros2msg schema
// parsed by @foxglove/rosmsg and each CDR message decoded by
// @foxglove/rosmsg2-serialization. Compares every message with the JSON the fixture
// writer produced (nodes/bag/examples/bag_fixture.rs).
//
//   node check_bag.mjs BAG.mcap EXPECTED.json
//
// Exit status 0 when every message, topic, type and time matches; 1 with the
// differences otherwise. In EXPECTED.json, log_time_ns and publish_time_ns are numbers
// or decimal strings.
import { open } from "node:fs/promises";
import { readFileSync } from "node:fs";

import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import zstd from "@foxglove/wasm-zstd";
import { McapIndexedReader } from "@mcap/core";

const [bagPath, jsonPath] = process.argv.slice(2);
if (!bagPath || !jsonPath) {
  console.error("usage: node check_bag.mjs BAG.mcap EXPECTED.json");
  process.exit(2);
}
const expected = JSON.parse(readFileSync(jsonPath, "utf8"));
const problems = [];
const fail = (what) => problems.push(what);

/** Decoded values in JSON's terms: typed arrays as arrays, bigints as numbers. */
function plain(value) {
  if (typeof value === "bigint") {
    const n = Number(value);
    return Number.isSafeInteger(n) ? n : `bigint ${value} is not safe in JSON`;
  }
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

/** Differences between a decoded value and the expected one, as "path: a != b" lines. */
function diff(actual, want, path, out) {
  if (Array.isArray(want)) {
    if (!Array.isArray(actual) || actual.length !== want.length) {
      out.push(`${path}: ${JSON.stringify(actual)} != ${JSON.stringify(want)}`);
      return;
    }
    want.forEach((w, i) => diff(actual[i], w, `${path}[${i}]`, out));
  } else if (want !== null && typeof want === "object") {
    if (actual === null || typeof actual !== "object") {
      out.push(`${path}: ${JSON.stringify(actual)} is not a message`);
      return;
    }
    const keys = new Set([...Object.keys(want), ...Object.keys(actual)]);
    for (const k of keys) {
      if (!(k in want)) out.push(`${path}.${k}: decoded but not published`);
      else if (!(k in actual)) out.push(`${path}.${k}: missing`);
      else diff(actual[k], want[k], `${path}.${k}`, out);
    }
  } else if (actual !== want) {
    out.push(`${path}: ${JSON.stringify(actual)} != ${JSON.stringify(want)}`);
  }
}

await zstd.isLoaded;
const handle = await open(bagPath, "r");
const size = BigInt((await handle.stat()).size);
const readable = {
  size: async () => size,
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    const { bytesRead } = await handle.read(buffer, 0, buffer.length, Number(offset));
    if (bytesRead !== buffer.length) throw new Error(`short read at ${offset}`);
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, decompressedSize) => zstd.decompress(data, Number(decompressedSize)) },
});

if (reader.header.profile !== "ros2") fail(`profile ${JSON.stringify(reader.header.profile)}, expected "ros2"`);
if (!reader.statistics) fail("no statistics record");
else if (Number(reader.statistics.messageCount) !== expected.messages.length) {
  fail(`statistics count ${reader.statistics.messageCount} messages, ${expected.messages.length} were written`);
}
if (reader.chunkIndexes.length < 2) fail(`${reader.chunkIndexes.length} chunk index(es); the fixture writes several chunks`);

const decoders = new Map();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (!schema) {
    fail(`${channel.topic}: no schema`);
    continue;
  }
  if (schema.encoding !== "ros2msg") fail(`${channel.topic}: schema encoding ${schema.encoding}`);
  if (channel.messageEncoding !== "cdr") fail(`${channel.topic}: message encoding ${channel.messageEncoding}`);
  if (!channel.metadata.get("offered_qos_profiles")?.startsWith("- history: ")) {
    fail(`${channel.topic}: offered_qos_profiles missing or not a YAML list`);
  }
  const text = new TextDecoder().decode(schema.data);
  decoders.set(id, { channel, schema, reader: new MessageReader(parseMessageDefinition(text, { ros2: true })) });
}

// Times may be JSON strings: wall-clock nanoseconds exceed 2^53, which a JSON number
// cannot carry exactly into JavaScript.
const want = new Map(expected.messages.map((m) => [`${m.topic}@${m.log_time_ns}`, m]));
let last = -1n;
let matched = 0;
for await (const message of reader.readMessages()) {
  const d = decoders.get(message.channelId);
  if (!d) continue;
  if (message.logTime < last) fail(`${d.channel.topic}: log time ${message.logTime} after ${last}: not in log-time order`);
  last = message.logTime;
  const key = `${d.channel.topic}@${message.logTime}`;
  const w = want.get(key);
  if (!w) {
    fail(`${key}: not published`);
    continue;
  }
  want.delete(key);
  if (d.schema.name !== w.type) fail(`${key}: schema ${d.schema.name}, expected ${w.type}`);
  if (String(message.publishTime) !== String(w.publish_time_ns)) fail(`${key}: publish time ${message.publishTime}, expected ${w.publish_time_ns}`);
  const out = [];
  diff(plain(d.reader.readMessage(message.data)), w.value, key, out);
  out.forEach(fail);
  matched += 1;
}
for (const key of want.keys()) fail(`${key}: published but not read`);

const metadata = new Map();
for await (const m of reader.readMetadata()) metadata.set(m.name, Object.fromEntries(m.metadata));
for (const [name, map] of Object.entries(expected.metadata)) {
  const out = [];
  diff(metadata.get(name) ?? null, map, `metadata ${name}`, out);
  out.forEach(fail);
}
await handle.close();

if (problems.length > 0) {
  console.error(problems.join("\n"));
  process.exit(1);
}
console.log(`foxglove: ${matched} messages on ${decoders.size} topics match (${reader.chunkIndexes.length} chunks)`);

// Independent reader of sgflow's recordings: the reference TypeScript MCAP reader (@mcap/core) and
// Foxglove's OMG IDL parser and CDR deserializer, given only the file. Shares no code with sgflow.
//
//   node read_recording.js FILE.mcap > decoded.jsonl
//
// Reads FILE twice: through its summary (McapIndexedReader: chunk indexes, message indexes) and as a
// stream with every CRC checked (McapStreamReader); both must give the same messages. Every message is
// decoded from the schema embedded in the file (its omgidl text, root type = the schema's name) and
// printed as one JSON line: {"topic", "log_time", "schema", "value"}, with typed arrays as plain arrays
// and 64-bit integers as decimal strings; a foxglove::CompressedImage message (the recorder's Foxglove
// view) also as "official", decoded with the definition from @foxglove/schemas. The last line is {"summary": {...}} with the per-topic counts
// and the statistics record. Exit 1 with a message on any error.
"use strict";

const fs = require("node:fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const { foxgloveMessageSchemas } = require("@foxglove/schemas/internal");
const { generateOmgIdl } = require("@foxglove/schemas/dist/internal/generateOmgIdl");

// foxglove::CompressedImage as @foxglove/schemas generates it, with the Time it includes inlined
// (Foxglove's omgidl Time: uint32 sec, uint32 nsec). Messages of a channel with that schema name are
// also decoded with this official definition, not only with the one the file embeds.
const officialImageReader = new MessageReader(
  "foxglove::CompressedImage",
  parseIDL(
    "module foxglove { struct Time { uint32 sec; uint32 nsec; }; };\n" +
      generateOmgIdl(foxgloveMessageSchemas.CompressedImage).replace(/^#include .*$/m, ""),
  ),
);

function plain(value) {
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === "object") {
    const out = {};
    for (const [k, v] of Object.entries(value)) out[k] = plain(v);
    return out;
  }
  return value;
}

async function main() {
  const path = process.argv[2];
  if (!path) throw new Error("usage: node read_recording.js FILE.mcap");
  const bytes = new Uint8Array(fs.readFileSync(path));
  const decompressHandlers = await loadDecompressHandlers();

  const readable = {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers });

  const readers = new Map(); // schema id -> MessageReader
  const floatFields = {}; // schema name -> paths of its float32 fields ("message.depth"), from the IDL
  const readerOf = (schema) => {
    let r = readers.get(schema.id);
    if (r === undefined) {
      if (schema.encoding !== "omgidl") throw new Error(`schema ${schema.name}: encoding ${schema.encoding}, expected omgidl`);
      const text = new TextDecoder().decode(schema.data);
      const definitions = parseIDL(text);
      r = new MessageReader(schema.name, definitions);
      readers.set(schema.id, r);
      const byName = new Map(definitions.map((d) => [d.name, d]));
      const paths = [];
      const walk = (typeName, prefix, depth) => {
        const d = byName.get(typeName);
        if (!d || depth > 32) return;
        for (const f of d.definitions || []) {
          const path = prefix ? `${prefix}.${f.name}` : f.name;
          if (f.isComplex) walk(f.type, path, depth + 1);
          else if (f.type === "float32") paths.push(path);
        }
      };
      walk(schema.name, "", 0);
      floatFields[schema.name] = paths;
    }
    return r;
  };

  const counts = {};
  const fromIndex = [];
  // File order: readMessages() without a time range yields log-time order; sgflow's own tools print
  // file order, so sort the index's messages by their position instead (chunk offset, then offset in it).
  for await (const m of indexed.readMessages({ validateCrcs: true })) {
    const channel = indexed.channelsById.get(m.channelId);
    const schema = indexed.schemasById.get(channel.schemaId);
    fromIndex.push({ m, channel, schema });
  }

  // The same file as a stream with CRC validation: the same messages, in file order.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(bytes);
  const streamed = [];
  const streamChannels = new Map();
  let statistics;
  let footer = false;
  for (let rec; (rec = stream.nextRecord()) !== undefined; ) {
    if (rec.type === "Channel") streamChannels.set(rec.id, rec);
    else if (rec.type === "Message") streamed.push(rec);
    else if (rec.type === "Statistics") statistics = rec;
    else if (rec.type === "Footer") footer = true;
  }
  if (!stream.done()) throw new Error("the stream reader did not reach the end of the file");
  if (!footer) throw new Error("no footer");
  if (streamed.length !== fromIndex.length) {
    throw new Error(`the indexed reader read ${fromIndex.length} messages, the stream reader ${streamed.length}`);
  }
  // Match the indexed messages to the streamed ones (file order) by channel, sequence, log time and bytes.
  const key = (m) => `${m.channelId}/${m.sequence}/${m.logTime}/${Buffer.from(m.data).toString("base64")}`;
  const pending = new Map();
  for (const e of fromIndex) {
    const k = key(e.m);
    if (!pending.has(k)) pending.set(k, []);
    pending.get(k).push(e);
  }
  for (const s of streamed) {
    const list = pending.get(key(s));
    if (!list || list.length === 0) throw new Error(`a streamed message of channel ${s.channelId} is not among the indexed ones`);
    const e = list.shift();
    const value = plain(readerOf(e.schema).readMessage(s.data));
    counts[e.channel.topic] = (counts[e.channel.topic] || 0) + 1;
    const line = {
      topic: e.channel.topic,
      log_time: s.logTime.toString(),
      publish_time: s.publishTime.toString(),
      sequence: s.sequence,
      schema: e.schema.name,
      value,
    };
    if (e.schema.name === "foxglove::CompressedImage") line.official = plain(officialImageReader.readMessage(s.data));
    process.stdout.write(JSON.stringify(line) + "\n");
  }
  const channels = {};
  for (const ch of indexed.channelsById.values()) {
    channels[ch.topic] = { schema: indexed.schemasById.get(ch.schemaId).name, encoding: ch.messageEncoding, metadata: Object.fromEntries(ch.metadata) };
  }
  process.stdout.write(
    JSON.stringify({
      summary: {
        counts,
        channels,
        statistics_messages: statistics ? statistics.messageCount.toString() : null,
        float_fields: floatFields,
        channel_counts: statistics ? Object.fromEntries([...statistics.channelMessageCounts].map(([id, n]) => [indexed.channelsById.get(id).topic, n.toString()])) : null,
        chunks: indexed.chunkIndexes.length,
        compressions: [...new Set(indexed.chunkIndexes.map((c) => c.compression || "none"))].sort(),
      },
    }) + "\n",
  );
}

main().catch((e) => {
  process.stderr.write(`read_recording.js: ${e && e.stack ? e.stack : e}\n`);
  process.exit(1);
});

// The converse check: a file written by the reference TypeScript MCAP writer (@mcap/core) with
// messages serialized by Foxglove's CDR serializer (@foxglove/omgidl-serialization), for sgflow to read.
//
//   node write_recording.js TEMPLATE.mcap OUT.mcap EXPECTED.jsonl
//
// TEMPLATE is a recording sgflow made: only its schema records and its channels' metadata are taken
// from it (the IDL text and the sgflow.type / sgflow.idl_hash a reader checks); the messages are new,
// generated here from a fixed pattern, serialized from the schema text and written in chunks of about
// 4 KiB (no compression: @mcap/core has no compressor). EXPECTED gets one JSON line per message written
// ({"topic", "log_time", "value"}, 64-bit integers as decimal strings), in file order.
"use strict";

const fs = require("node:fs");
const { McapIndexedReader, McapWriter } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageWriter } = require("@foxglove/omgidl-serialization");

class FileWritable {
  constructor(path) {
    this.fd = fs.openSync(path, "w");
    this.pos = 0n;
  }
  async write(buffer) {
    fs.writeSync(this.fd, buffer);
    this.pos += BigInt(buffer.byteLength);
  }
  position() {
    return this.pos;
  }
  close() {
    fs.closeSync(this.fd);
  }
}

// Values for the types the template holds; anything else is left out. i: the message's index.
const makers = {
  "sgflow.msg.Int": (i) => ({ value: BigInt(i * i - 50) }),
  "sgflow.msg.Detections": (i) => ({
    stamp_ns: BigInt(1000 + i),
    view: i,
    detections: Array.from({ length: i % 4 }, (_, k) => ({
      box: { x: 1.5 * k, y: 2.25 * i, width: 10.5 + k, height: 20.75 + i },
      class_name: ["apple", "bowl", "red block", "m\u00fcsli"][k],
      score: 1 / (k + 2),
      position_in_base: { x: 0.125 * k, y: -0.5 * i, z: 0.75 },
      has_position: k % 2 === 1,
      extent_min: { x: -0.1 * k, y: -0.2, z: 0 },
      extent_max: { x: 0.1 * k, y: 0.2, z: 0.3 },
      depth: 0.5 + i / 7,
      pixels: 100 * k + i,
      truth: k === 0 ? "" : `obj_${i}_${k}`,
      attributes: k === 2 ? ["open"] : [],
    })),
  }),
};

function plain(value) {
  if (typeof value === "bigint") return value.toString();
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === "object") return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  return value;
}

async function main() {
  const [template, out, expectedPath] = process.argv.slice(2);
  if (!expectedPath) throw new Error("usage: node write_recording.js TEMPLATE.mcap OUT.mcap EXPECTED.jsonl");
  const bytes = new Uint8Array(fs.readFileSync(template));
  const readable = { size: async () => BigInt(bytes.byteLength), read: async (o, s) => bytes.subarray(Number(o), Number(o + s)) };
  const src = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });

  const file = new FileWritable(out);
  const writer = new McapWriter({ writable: file, chunkSize: 4096 });
  await writer.start({ profile: "", library: "@mcap/core (sgflow oracle)" });
  const channels = [];
  const schemaIds = new Map();
  for (const ch of src.channelsById.values()) {
    const type = ch.metadata.get("sgflow.type");
    if (!(type in makers)) continue;
    const schema = src.schemasById.get(ch.schemaId);
    if (!schemaIds.has(schema.id)) {
      schemaIds.set(schema.id, await writer.registerSchema({ name: schema.name, encoding: schema.encoding, data: schema.data }));
    }
    const id = await writer.registerChannel({
      topic: ch.topic,
      schemaId: schemaIds.get(schema.id),
      messageEncoding: "cdr",
      metadata: new Map([...ch.metadata].filter(([k]) => k === "sgflow.type" || k === "sgflow.idl_hash")),
    });
    const idl = parseIDL(new TextDecoder().decode(schema.data));
    channels.push({ id, topic: ch.topic, make: makers[type], writer: new MessageWriter(schema.name, idl) });
  }
  if (channels.length === 0) throw new Error(`${template} has no channel of the types ${Object.keys(makers).join(", ")}`);

  const lines = [];
  for (let i = 0; i < 40; ++i) {
    for (const [c, ch] of channels.entries()) {
      const stamp = BigInt(i * 1_000_000 + c);
      const value = {
        edge_sequence: BigInt(i),
        source_sequence: BigInt(100 + i),
        stamp_ns: stamp,
        episode: BigInt(i >> 3),
        origin: c,
        end_of_stream: 0,
        message: ch.make(i),
      };
      const data = ch.writer.writeMessage(value);
      await writer.addMessage({ channelId: ch.id, sequence: 100 + i, logTime: stamp, publishTime: stamp, data });
      lines.push(JSON.stringify({ topic: ch.topic, log_time: stamp.toString(), value: plain(value) }));
    }
  }
  await writer.end();
  file.close();
  fs.writeFileSync(expectedPath, lines.join("\n") + "\n");
}

main().catch((e) => {
  process.stderr.write(`write_recording.js: ${e && e.stack ? e.stack : e}\n`);
  process.exit(1);
});

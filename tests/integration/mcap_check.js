// Reads an MCAP file with the outside reader, @mcap/core (Foxglove's), and prints what it found
// as JSON for test_record.py to judge:
//   NODE_PATH=scripts/node/node_modules node tests/integration/mcap_check.js FILE.mcap [CRASH.mcap]
// McapIndexedReader reads through the footer, summary and chunk indexes (checking the summary's
// and every chunk's CRC); McapStreamReader reads the file start to end (checking the structure);
// the data section's CRC is checked here with @foxglove/crc. With CRASH.mcap, it also writes there
// what a recorder killed after its last chunk would leave (the file up to its Data End record,
// less one byte) and reads that with the stream reader.
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { crc32 } = require("@foxglove/crc");

class FileReadable {
  constructor(fd, size) {
    this.fd = fd;
    this.bytes = size;
  }
  async size() {
    return BigInt(this.bytes);
  }
  async read(offset, length) {
    const buf = Buffer.alloc(Number(length));
    fs.readSync(this.fd, buf, 0, Number(length), Number(offset));
    return new Uint8Array(buf.buffer, buf.byteOffset, buf.length);
  }
}

function streamRead(bytes) {
  const reader = new McapStreamReader({ validateCrcs: true });
  reader.append(bytes);
  const counts = {};
  const channels = new Map();
  let footer = false;
  let error = null;
  try {
    for (let r; (r = reader.nextRecord()); ) {
      if (r.type === "Channel") channels.set(r.id, r.topic);
      if (r.type === "Message") {
        const topic = channels.get(r.channelId);
        counts[topic] = (counts[topic] || 0) + 1;
      }
      if (r.type === "Footer") footer = true;
    }
  } catch (e) {
    error = String(e);
  }
  return { counts, footer, done: reader.done(), error };
}

async function main() {
  const [path, crash] = process.argv.slice(2);
  const bytes = fs.readFileSync(path);
  const fd = fs.openSync(path, "r");
  const reader = await McapIndexedReader.Initialize({
    readable: new FileReadable(fd, bytes.length),
  });
  const channels = [...reader.channelsById.values()].map((c) => ({
    id: c.id,
    topic: c.topic,
    message_encoding: c.messageEncoding,
    schema_name: reader.schemasById.get(c.schemaId)?.name ?? null,
    schema_encoding: reader.schemasById.get(c.schemaId)?.encoding ?? null,
  }));
  const messages = [];
  let undecodable = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const topic = reader.channelsById.get(m.channelId).topic;
    let json = null;
    try {
      json = JSON.parse(new TextDecoder().decode(m.data));
    } catch (e) {
      undecodable += 1;
    }
    messages.push({
      topic,
      channel_id: m.channelId,
      sequence: m.sequence,
      log_time_ns: m.logTime.toString(),
      publish_time_ns: m.publishTime.toString(),
      json,
    });
  }
  fs.closeSync(fd);
  const s = reader.statistics;
  const dataCrc = crc32(bytes.subarray(0, Number(reader.dataEndOffset)));
  const out = {
    library: reader.header.library,
    channels,
    chunk_count: reader.chunkIndexes.length,
    statistics: s && {
      message_count: s.messageCount.toString(),
      channel_count: s.channelCount,
      chunk_count: s.chunkCount,
      message_start_time_ns: s.messageStartTime.toString(),
      message_end_time_ns: s.messageEndTime.toString(),
      channel_message_counts: Object.fromEntries(
        [...s.channelMessageCounts].map(([id, n]) => [id, n.toString()]),
      ),
    },
    data_section_crc: reader.dataSectionCrc ?? 0,
    data_section_crc_computed: dataCrc,
    messages,
    undecodable,
    stream: streamRead(bytes),
  };
  if (crash) {
    const cut = bytes.subarray(0, Number(reader.dataEndOffset) - 1);
    fs.writeFileSync(crash, cut);
    out.crash_stream = streamRead(cut);
  }
  process.stdout.write(JSON.stringify(out));
}

main().catch((e) => {
  process.stderr.write(`mcap_check: ${e.stack || e}\n`);
  process.exit(1);
});

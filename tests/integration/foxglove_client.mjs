// An outside Foxglove client for the tests: @foxglove/ws-protocol's FoxgloveClient over the `ws`
// package. Connects, subscribes to every advertised channel, decodes each message as JSON,
// checks it against its channel's advertised JSON Schema, and prints one JSON line per event:
//   {"event":"advertise","channels":[...]}
//   {"event":"message","topic":"/tf","receive_ns":"...","timestamp_ns":"...","message":{...}}
//   {"event":"status", ...}    {"event":"invalid", "topic":..., "error":...}
// Runs until stdin closes, then prints {"event":"done"} and exits. For wss:// the environment's
// FOXGLOVE_CA names the PEM file of the CA to trust (the server's certificate is checked
// against it and its name, as any TLS client would).
//
//   NODE_PATH=scripts/node/node_modules node tests/integration/foxglove_client.mjs ws://127.0.0.1:8765 [token]
import fs from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";

// ES modules ignore NODE_PATH: resolve the packages from it by hand.
const nodePath = (process.env.NODE_PATH || "").split(path.delimiter).filter(Boolean);
const require = createRequire(path.join(nodePath[0] || process.cwd(), "noop.js"));
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, token] = process.argv.slice(2);
const headers = token ? { Authorization: `Bearer ${token}` } : {};
const tls = process.env.FOXGLOVE_CA ? { ca: fs.readFileSync(process.env.FOXGLOVE_CA) } : {};
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL], { headers, ...tls });
const client = new FoxgloveClient({ ws });
const out = (obj) =>
  process.stdout.write(JSON.stringify(obj, (k, v) => (typeof v === "bigint" ? v.toString() : v)) + "\n");

// A strict JSON Schema check for the subset the server's schemas use: type (one or a list),
// properties (and no property the schema does not declare), items, oneOf of consts.
function check(schema, value, where) {
  if (schema.oneOf) {
    if (!schema.oneOf.some((alt) => alt.const === value)) {
      throw new Error(`${where}: ${JSON.stringify(value)} is none of ${schema.title}`);
    }
    return;
  }
  const types = schema.type === undefined ? [] : [].concat(schema.type);
  const kind =
    value === null ? "null"
    : Array.isArray(value) ? "array"
    : Number.isInteger(value) && types.includes("integer") ? "integer"
    : typeof value;
  if (types.length && !types.includes(kind)) {
    throw new Error(`${where}: expected ${types.join("|")}, got ${kind}`);
  }
  if (kind === "integer" || kind === "number") {
    if (schema.minimum !== undefined && value < schema.minimum) throw new Error(`${where}: below minimum`);
    if (schema.maximum !== undefined && value > schema.maximum) throw new Error(`${where}: above maximum`);
  }
  if (kind === "object" && schema.properties) {
    for (const [key, v] of Object.entries(value)) {
      if (!(key in schema.properties)) throw new Error(`${where}.${key}: not in the schema`);
      check(schema.properties[key], v, `${where}.${key}`);
    }
  }
  if (kind === "array" && schema.items) value.forEach((v, i) => check(schema.items, v, `${where}[${i}]`));
}

const channels = new Map();
const decoder = new TextDecoder();
client.on("open", () => out({ event: "open" }));
client.on("error", (e) => out({ event: "error", error: String(e && e.message ? e.message : e) }));
client.on("close", (e) => out({ event: "close", code: e && e.code }));
client.on("serverInfo", (info) => out({ event: "serverInfo", info }));
client.on("status", (s) => out({ event: "status", status: s }));
client.on("advertise", (list) => {
  for (const c of list) {
    const schema = c.schemaEncoding === "jsonschema" ? JSON.parse(c.schema) : null;
    const subscriptionId = client.subscribe(c.id);
    channels.set(subscriptionId, { ...c, schema });
  }
  out({ event: "advertise", channels: list.map(({ schema, ...rest }) => rest) });
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const receive_ns = BigInt(Date.now()) * 1000000n;
  const c = channels.get(subscriptionId);
  if (!c) return out({ event: "invalid", error: `unknown subscription ${subscriptionId}` });
  let message;
  try {
    message = JSON.parse(decoder.decode(data));
    if (c.encoding !== "json") throw new Error(`encoding ${c.encoding}`);
    if (!c.schema) throw new Error(`schema encoding ${c.schemaEncoding}`);
    check(c.schema, message, c.topic);
  } catch (e) {
    return out({ event: "invalid", topic: c.topic, error: String(e.message || e) });
  }
  out({ event: "message", topic: c.topic, schemaName: c.schemaName, receive_ns, timestamp_ns: timestamp, message });
});

process.stdin.resume();
process.stdin.on("end", () => {
  out({ event: "done" });
  client.close();
  process.exit(0);
});

"""A small MCAP reader (https://mcap.dev/spec, major version 0), enough for armplan's recordings.

    f = mcap.read("run.mcap")
    for m in f.messages:  # in file order
        print(m.channel.topic, m.log_time_ns, json.loads(m.data))

Reads every record in file order: Schema, Channel and Message records straight in the data
section or inside uncompressed chunks (their CRCs checked), and the summary's Statistics when the
file has one. A file cut short (a recorder that crashed) reads up to its last whole record, with
`complete` False and `truncated_at` the offset where it stopped. Compressed chunks (zstd, lz4)
are refused: armplan writes none, and Debian's Python has no lz4/zstd modules to read them.
"""
from __future__ import annotations

import dataclasses
import struct
import zlib

MAGIC = b"\x89MCAP0\r\n"

_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_STATISTICS, _DATA_END = 0x0B, 0x0F


class McapError(Exception):
    """The file is not MCAP, or a CRC or a length in it is wrong."""


@dataclasses.dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclasses.dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclasses.dataclass(frozen=True)
class Message:
    channel: Channel
    sequence: int
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclasses.dataclass(frozen=True)
class Statistics:
    message_count: int
    schema_count: int
    channel_count: int
    chunk_count: int
    message_start_time_ns: int
    message_end_time_ns: int
    channel_message_counts: dict[int, int]


@dataclasses.dataclass
class McapFile:
    library: str = ""
    profile: str = ""
    schemas: dict[int, Schema] = dataclasses.field(default_factory=dict)
    channels: dict[int, Channel] = dataclasses.field(default_factory=dict)
    messages: list[Message] = dataclasses.field(default_factory=list)
    statistics: Statistics | None = None
    chunk_count: int = 0
    complete: bool = False  # the Footer and the closing magic were there
    truncated_at: int | None = None  # where a file cut short stopped being readable

    def topics(self) -> dict[str, int]:
        """Messages per topic, counted from the messages read."""
        out: dict[str, int] = {c.topic: 0 for c in self.channels.values()}
        for m in self.messages:
            out[m.channel.topic] += 1
        return out


class _Cursor:
    def __init__(self, data: bytes | memoryview, offset: int = 0):
        self.data = memoryview(data)
        self.pos = offset

    def take(self, n: int) -> memoryview:
        if self.pos + n > len(self.data):
            raise EOFError(self.pos)
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def u8(self) -> int:
        return self.take(1)[0]

    def u16(self) -> int:
        return struct.unpack("<H", self.take(2))[0]

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def u64(self) -> int:
        return struct.unpack("<Q", self.take(8))[0]

    def string(self) -> str:
        return bytes(self.take(self.u32())).decode("utf-8")

    def string_map(self) -> dict[str, str]:
        inner = _Cursor(self.take(self.u32()))
        out = {}
        while inner.pos < len(inner.data):
            key = inner.string()
            out[key] = inner.string()
        return out

    def id_map(self) -> dict[int, int]:
        inner = _Cursor(self.take(self.u32()))
        out = {}
        while inner.pos < len(inner.data):
            key = inner.u16()
            out[key] = inner.u64()
        return out


def _records(data: memoryview, start: int):
    """(opcode, body, offset) of each whole record from start; EOFError at a cut record."""
    c = _Cursor(data, start)
    while c.pos < len(data):
        at = c.pos
        try:
            opcode = c.u8()
            body = c.take(c.u64())
        except EOFError:
            raise EOFError(at) from None
        yield opcode, body, at


def _read_chunk(f: McapFile, body: memoryview) -> None:
    c = _Cursor(body)
    c.u64()  # message_start_time
    c.u64()  # message_end_time
    uncompressed_size = c.u64()
    crc = c.u32()
    compression = c.string()
    records = c.take(c.u64())
    if compression:
        raise McapError(f"chunk compression: expected none, got {compression!r}")
    if len(records) != uncompressed_size:
        raise McapError(f"chunk: expected {uncompressed_size} bytes of records, "
                        f"got {len(records)}")
    if crc and zlib.crc32(records) != crc:
        raise McapError(f"chunk CRC: expected {crc:#010x}, got {zlib.crc32(records):#010x}")
    try:
        for opcode, inner, _ in _records(records, 0):
            _read_record(f, opcode, inner)
    except EOFError as e:  # a whole chunk whose records do not add up: damage, not a cut
        raise McapError(f"chunk record at {e.args[0]}: expected a whole record") from None


def _read_record(f: McapFile, opcode: int, body: memoryview) -> None:
    c = _Cursor(body)
    if opcode == _SCHEMA:
        s = Schema(c.u16(), c.string(), c.string(), bytes(c.take(c.u32())))
        f.schemas[s.id] = s
    elif opcode == _CHANNEL:
        ch = Channel(c.u16(), c.u16(), c.string(), c.string(), c.string_map())
        f.channels[ch.id] = ch
    elif opcode == _MESSAGE:
        channel_id = c.u16()
        if channel_id not in f.channels:
            raise McapError(f"message on channel {channel_id}: expected its Channel record first")
        f.messages.append(Message(f.channels[channel_id], c.u32(), c.u64(), c.u64(),
                                  bytes(body[c.pos:])))
    elif opcode == _CHUNK:
        f.chunk_count += 1
        _read_chunk(f, body)


def _statistics(body: memoryview) -> Statistics:
    c = _Cursor(body)
    message_count, schema_count, channel_count = c.u64(), c.u16(), c.u32()
    c.u32()  # attachment_count
    c.u32()  # metadata_count
    chunk_count = c.u32()
    return Statistics(message_count, schema_count, channel_count, chunk_count, c.u64(), c.u64(),
                      c.id_map())


def read(path: str) -> McapFile:
    """The whole file; McapError when it is not MCAP or is damaged (not merely cut short)."""
    with open(path, "rb") as fh:
        data = memoryview(fh.read())
    if bytes(data[:8]) != MAGIC:
        raise McapError(f"{path}: expected the MCAP magic, got {bytes(data[:8])!r}")
    f = McapFile()
    in_summary = False
    end = len(data) - 8 if bytes(data[-8:]) == MAGIC and len(data) >= 16 else len(data)
    try:
        for opcode, body, at in _records(data[:end], 8):
            if opcode == _HEADER:
                c = _Cursor(body)
                f.profile, f.library = c.string(), c.string()
            elif opcode == _DATA_END:
                in_summary = True
            elif opcode == _FOOTER:
                f.complete = end == len(data) - 8 and at + 9 + len(body) == end
            elif opcode == _STATISTICS:
                f.statistics = _statistics(body)
            elif not in_summary:
                _read_record(f, opcode, body)
    except EOFError as e:
        f.truncated_at = e.args[0] if e.args else None
    return f

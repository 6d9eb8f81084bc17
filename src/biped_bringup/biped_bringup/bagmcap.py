"""A lean MCAP file writer (MCAP format version 0, https://mcap.dev/spec): what bagio's segments are written
with. No rclpy, no ROS message packages.

Why not ``mcap.writer.Writer``: it builds every Message record through several Python calls (~50 us per
message here, as much as rosbags' writer); the recorder writes ~8 messages per 1 kHz tick, so the writer
was most of its CPU. Here a message costs one ``struct.pack`` and two ``bytearray`` appends. The file is an
ordinary indexed MCAP that ``mcap``'s reader, rosbags and rosbag2_storage_mcap read (tested with the first
two in test_bagmcap.py):

    magic, Header(profile, library),
    Chunk* (uncompressed, no CRC, as rosbag2's mcap plugin writes by default: schemas and channels go into
            the chunk before their first message), each followed by its MessageIndex records,
    Metadata* (the rosbag2 plugin's "rosbag2" record), DataEnd,
    summary: Schema*, Channel*, Statistics, ChunkIndex*, MetadataIndex*, SummaryOffset*, Footer, magic.

Times are ns (uint64). bagio writes log times in non-decreasing order, so each MessageIndex is sorted by log
time; the chunk and file time ranges are right in any order.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import BinaryIO, Final

MAGIC: Final = b"\x89MCAP0\r\n"
CHUNK_SIZE: Final = 768 * 1024  # bytes of records per chunk: the C++ McapWriter's (rosbag2's) default

# opcodes (spec "Records")
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F

# opcode, record length, channel id, sequence, log time, publish time (then the data)
_MESSAGE_HEAD: Final = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED: Final = 2 + 4 + 8 + 8  # bytes of a Message record's content before its data


def _str(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _map(m: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in m.items())
    return struct.pack("<I", len(body)) + body


def _record(op: int, content: bytes) -> bytes:
    return struct.pack("<BQ", op, len(content)) + content


class McapWriter:
    """Write one MCAP file (module docstring).

    Usage::

        w = McapWriter(path, profile="ros2", library="biped_bringup")
        sid = w.add_schema("std_msgs/msg/String", "ros2msg", b"string data")
        cid = w.add_channel("/chatter", "cdr", sid, {"offered_qos_profiles": "..."})
        w.write(cid, log_time_ns, publish_time_ns, cdr_bytes)
        w.finish()

    Statistics of what was written: ``message_count``, ``message_start_time``/``message_end_time`` (ns of
    log time; 0 when empty), ``channel_message_counts`` (channel id -> messages).
    """

    def __init__(self, path: str | Path, profile: str = "ros2", library: str = "biped_bringup.bagmcap",
                 chunk_size: int = CHUNK_SIZE) -> None:
        self.path = Path(path)
        self._f: BinaryIO = open(self.path, "xb")  # noqa: SIM115 (closed in finish/abort)
        self._f.write(MAGIC + _record(OP_HEADER, _str(profile) + _str(library)))
        self._pos = self._f.tell()
        self.chunk_size = int(chunk_size)
        self._schemas: list[bytes] = []  # Schema records, in id order (ids from 1)
        self._channels: list[bytes] = []  # Channel records, in id order (ids from 1)
        self._chunk = bytearray()
        self._chunk_index: dict[int, list[int]] = {}  # channel id -> [log time, offset, ...] in the chunk
        self._chunk_start = self._chunk_end = 0
        self._chunk_indexes: list[bytes] = []  # ChunkIndex records
        self._metadata_indexes: list[bytes] = []  # MetadataIndex records
        self.message_count = 0
        self.message_start_time = 0
        self.message_end_time = 0
        self.channel_message_counts: dict[int, int] = {}
        self.metadata_count = 0
        self._finished = False

    # -- API --------------------------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A Schema record (e.g. name 'pkg/msg/Type', encoding 'ros2msg', data its definition); its id."""
        sid = len(self._schemas) + 1
        rec = _record(OP_SCHEMA, struct.pack("<H", sid) + _str(name) + _str(encoding)
                      + struct.pack("<I", len(data)) + bytes(data))
        self._schemas.append(rec)
        self._chunk += rec
        return sid

    def add_channel(self, topic: str, message_encoding: str, schema_id: int,
                    metadata: Mapping[str, str] | None = None) -> int:
        """A Channel record (before the channel's first message); its id."""
        if not 0 <= schema_id <= len(self._schemas):
            raise ValueError(f"schema id {schema_id} was not added")
        cid = len(self._channels) + 1
        rec = _record(OP_CHANNEL, struct.pack("<HH", cid, schema_id) + _str(topic) + _str(message_encoding)
                      + _map(metadata or {}))
        self._channels.append(rec)
        self.channel_message_counts[cid] = 0
        self._chunk += rec
        return cid

    def write(self, channel_id: int, log_time: int, publish_time: int, data: bytes | memoryview) -> None:
        """One Message record (sequence 0, as rosbag2 writes): log_time, publish_time ns >= 0."""
        chunk = self._chunk
        if not self._chunk_index:  # the chunk's first message
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        idx = self._chunk_index.get(channel_id)
        if idx is None:
            if channel_id not in self.channel_message_counts:
                raise ValueError(f"channel id {channel_id} was not added")
            idx = self._chunk_index[channel_id] = []
        idx += (log_time, len(chunk))
        chunk += _MESSAGE_HEAD.pack(OP_MESSAGE, _MESSAGE_FIXED + len(data), channel_id, 0, log_time,
                                    publish_time)
        chunk += data
        if self.message_count == 0:
            self.message_start_time = self.message_end_time = log_time
        elif log_time < self.message_start_time:
            self.message_start_time = log_time
        elif log_time > self.message_end_time:
            self.message_end_time = log_time
        self.message_count += 1
        self.channel_message_counts[channel_id] += 1
        if len(chunk) >= self.chunk_size:
            self._flush_chunk()

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        """A Metadata record (outside the chunks, indexed in the summary)."""
        self._flush_chunk()
        rec = _record(OP_METADATA, _str(name) + _map(metadata))
        self._metadata_indexes.append(_record(OP_METADATA_INDEX, struct.pack("<QQ", self._pos, len(rec))
                                              + _str(name)))
        self._emit(rec)
        self.metadata_count += 1

    def finish(self) -> None:
        """Write the last chunk, the summary and the footer, and close the file."""
        if self._finished:
            return
        self._flush_chunk()
        self._emit(_record(OP_DATA_END, struct.pack("<I", 0)))  # 0: no data section CRC
        summary_start = self._pos
        groups: list[tuple[int, bytes]] = [
            (OP_SCHEMA, b"".join(self._schemas)),
            (OP_CHANNEL, b"".join(self._channels)),
            (OP_STATISTICS, _record(OP_STATISTICS, self._statistics())),
            (OP_CHUNK_INDEX, b"".join(self._chunk_indexes)),
            (OP_METADATA_INDEX, b"".join(self._metadata_indexes)),
        ]
        summary = bytearray()
        offsets = bytearray()
        for op, body in groups:
            if body:
                offsets += _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, summary_start + len(summary),
                                                                   len(body)))
                summary += body
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start), crc)
        self._f.write(summary)
        self._f.write(_record(OP_FOOTER, struct.pack("<QQI", summary_start, summary_offset_start, crc)))
        self._f.write(MAGIC)
        self._f.close()
        self._finished = True

    def abort(self) -> None:
        """Close the file as it is (no summary; not a complete MCAP)."""
        if not self._finished:
            self._f.close()
            self._finished = True

    # -- internals --------------------------------------------------------------------------------------
    def _emit(self, b: bytes | bytearray) -> None:
        self._f.write(b)
        self._pos += len(b)

    def _statistics(self) -> bytes:
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self.channel_message_counts.items())
        return (struct.pack("<QHIIIIQQ", self.message_count, len(self._schemas), len(self._channels), 0,
                            self.metadata_count, len(self._chunk_indexes), self.message_start_time,
                            self.message_end_time)
                + struct.pack("<I", len(counts)) + counts)

    def _flush_chunk(self) -> None:
        """Write the open chunk (if it holds anything), its MessageIndex records, and keep its ChunkIndex."""
        records = bytes(self._chunk)
        if not records:
            return
        start, end = (self._chunk_start, self._chunk_end) if self._chunk_index else (0, 0)
        chunk = _record(OP_CHUNK, struct.pack("<QQQI", start, end, len(records), 0) + _str("")
                        + struct.pack("<Q", len(records)) + records)
        chunk_offset = self._pos
        self._emit(chunk)
        index_offsets = bytearray()
        index_start = self._pos
        for cid, pairs in self._chunk_index.items():
            index_offsets += struct.pack("<HQ", cid, self._pos)
            self._emit(_record(OP_MESSAGE_INDEX, struct.pack(f"<HI{len(pairs)}Q", cid, 8 * len(pairs),
                                                              *pairs)))
        self._chunk_indexes.append(_record(OP_CHUNK_INDEX, struct.pack("<QQQQ", start, end, chunk_offset,
                                                                       len(chunk))
                                           + struct.pack("<I", len(index_offsets)) + index_offsets
                                           + struct.pack("<Q", self._pos - index_start) + _str("")
                                           + struct.pack("<QQ", len(records), len(records))))
        self._chunk = bytearray()
        self._chunk_index = {}
        self._f.flush()  # a whole chunk reaches the OS: a killed writer leaves it on disk (biped bag-recover)

"""`biped bag-recover BAG`: what a killed recorder left open, closed as a segment of the bag (rosbag2's
`ros2 bag reindex` for this project's bags). No rclpy here.

A recorder stopped by SIGKILL (or a power cut) never closes its open segment, BAG/.open/<name>.mcap: an MCAP
without summary or footer that metadata.yaml does not list, which readers then skip (bagio.read_bag warns).
Its complete chunks are on disk (bagmcap writes each chunk when it is full, ~768 KB, about 0.6 s of a run):
:func:`recover` stream-reads the file up to its first incomplete record, writes what it read as an ordinary
closed segment BAG/<name>.mcap (same schemas, channels, log and publish times, bytes) with its "rosbag2"
metadata record, and rewrites metadata.yaml with that file added: file list, message counts, time range,
topics (a topic first seen in the open segment gets the type and offered QoS of its channel). What was in
the last, incomplete chunk (and in the recorder's memory) is lost, and reported. The run's metrics.json
was written from the closed segments: `biped report BAG --out DIR` recomputes it from the recovered bag.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from biped_bringup.bagio import LIBRARY, OPEN_DIR, BagError, bag_metadata, dump_metadata, segment_entry
from biped_bringup.bagmcap import MAGIC, McapWriter


@dataclass(frozen=True)
class Recovered:
    """One recovered segment: its file name, the messages read back, and whether what followed them was lost
    (the file ended inside a record, or a record did not parse)."""

    name: str
    messages: int
    truncated: bool


def _complete_length(data: bytes) -> int:
    """Bytes of `data` (an MCAP file) up to the end of its last complete top-level record."""
    import struct

    pos = len(MAGIC)
    while pos + 9 <= len(data):
        (length,) = struct.unpack_from("<Q", data, pos + 1)  # opcode (1 byte), record length (8)
        if pos + 9 + length > len(data):
            break
        pos += 9 + length
    return pos


def _read_open_segment(path: Path) -> tuple[list[Any], list[Any], list[Any], bool]:
    """(schemas, channels, messages, truncated) of an unclosed MCAP: every record of its complete top-level
    records (the chunks) in file order; truncated: the file ends inside a record, or a record does not
    parse (what follows it is lost)."""
    import io

    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    data = path.read_bytes()
    end = _complete_length(data)
    schemas, channels, messages = [], [], []
    broken = False
    try:
        for rec in StreamReader(io.BytesIO(data[:end])).records:
            if isinstance(rec, Schema):
                schemas.append(rec)
            elif isinstance(rec, Channel):
                channels.append(rec)
            elif isinstance(rec, Message):
                messages.append(rec)
    except EndOfFile:  # a file without footer ends so: expected here
        pass
    except Exception:  # noqa: BLE001 (a damaged record, e.g. zeros a power loss left: keep what came before)
        broken = True
    return schemas, channels, messages, broken or end < len(data)


def _topic_entry(channel: Any, schemas: dict[int, Any], count: int) -> dict[str, Any]:
    qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles") or "[]") or []
    return {"topic_metadata": {"name": channel.topic, "type": schemas[channel.schema_id].name,
                               "serialization_format": channel.message_encoding,
                               "offered_qos_profiles": qos,
                               "type_description_hash": channel.metadata.get("topic_type_hash", "")},
            "message_count": count}


def recover(bag: str | Path) -> list[Recovered]:
    """Close every open segment of the bag folder `bag` (module docstring); [] when there is none.
    BagError when `bag` is not a folder."""
    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f"{bag}: not a bag folder")
    open_dir = bag / OPEN_DIR
    if not open_dir.is_dir() or not any(open_dir.glob("*.mcap")):
        return []
    meta_path = bag / "metadata.yaml"
    info: dict[str, Any] = (yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
                            if meta_path.exists() else {"files": [], "topics_with_message_count": []})
    files: list[dict[str, Any]] = list(info.get("files") or [])
    topics = {t["topic_metadata"]["name"]: t for t in info.get("topics_with_message_count") or []}
    done = []
    for seg in sorted(open_dir.glob("*.mcap"), key=lambda f: (len(f.name), f.name)):  # bag_2 before bag_10
        schemas, channels, messages, truncated = _read_open_segment(seg)
        target = bag / seg.name
        if target.exists():
            raise BagError(f"{target} exists: not overwriting it with the open segment {seg}")
        w = McapWriter(bag / f"{seg.name}.tmp", profile="ros2", library=LIBRARY)
        sid = {s.id: w.add_schema(s.name, s.encoding, s.data) for s in schemas}
        by_id = {s.id: s for s in schemas}
        cid = {c.id: w.add_channel(c.topic, c.message_encoding, sid.get(c.schema_id, 0), c.metadata)
               for c in channels}
        for m in messages:
            w.write(cid[m.channel_id], m.log_time, m.publish_time, m.data)
        for c in channels:
            n = w.channel_message_counts[cid[c.id]]
            if c.topic in topics:
                topics[c.topic]["message_count"] += n
            elif c.schema_id in by_id:
                topics[c.topic] = _topic_entry(c, by_id, n)
        files.append(segment_entry(seg.name, w))
        info = bag_metadata(files, list(topics.values()), info.get("custom_data"))
        w.add_metadata("rosbag2", {"serialized_metadata": dump_metadata(info)})
        w.finish()
        os.replace(bag / f"{seg.name}.tmp", target)
        seg.unlink()
        done.append(Recovered(seg.name, len(messages), truncated))
    tmp = bag / "metadata.yaml.tmp"
    tmp.write_text(dump_metadata({"rosbag2_bagfile_information": info}))
    os.replace(tmp, meta_path)
    shutil.rmtree(open_dir, ignore_errors=True)
    return done


def main(argv: list[str]) -> int:
    """`biped bag-recover BAG [BAG ...]`: 0, or 2 when a folder is not a bag."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="biped bag-recover", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bags", nargs="+", help="bag folders (e.g. OUT/bag of a biped run)")
    a = p.parse_args(argv)
    code = 0
    for b in a.bags:
        try:
            segs = recover(b)
        except BagError as e:
            print(f"biped bag-recover: {e}", file=sys.stderr)
            code = 2
            continue
        if not segs:
            print(f"{b}: no open segment, nothing to recover")
        for r in segs:
            tail = "; the file ended inside a chunk: its last chunk is lost" if r.truncated else ""
            print(f"{b}: recovered {r.name}, {r.messages} messages{tail}")
    return code

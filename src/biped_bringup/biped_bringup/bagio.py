"""Segmented rosbag2 (MCAP) recording and reading with the ``rosbags`` library. No rclpy.

Layout of a bag directory ``DIR`` written by :class:`SegmentedBagWriter`::

    DIR/metadata.yaml        rosbag2 metadata (version 9, storage mcap) listing the CLOSED segments only;
                             rewritten atomically (tmp file + rename) each time a segment closes
    DIR/DIR_0.mcap           closed segments, each a complete MCAP file with footer and summary
    DIR/DIR_1.mcap           (the naming of a natively split rosbag2)
    ...
    DIR/.open/DIR_<n>/       the segment being written (a rosbags Writer folder); moved to DIR/ on close

``DIR`` is one ordinary multi-file rosbag2: ``rosbags`` reads it (``rosbags.rosbag2.Reader(DIR)`` or
``AnyReader([DIR])``) and so does ``ros2 bag info DIR`` / ``ros2 bag play DIR`` on a native install.
rosbags writes an MCAP footer and the metadata only on close, so a segment is rolled over every
``segment_seconds`` of message time (and whenever the caller calls :meth:`SegmentedBagWriter.roll`, the
recorder does on a wall-clock timer): a process killed with SIGKILL loses at most the open segment; the
closed ones stay listed in ``metadata.yaml`` and readable. :func:`read_bag` warns about an unclosed
leftover in ``.open/`` and skips it.

Message timestamps are whatever the caller passes (the recorder passes simulated time, ns; an odd header
stamp is logged at the latest /clock, see StampedRecorder). A message whose CDR does not deserialize is
stored as received; :func:`read_bag` skips it with a warning. Data are
written as the serialized CDR bytes received (no deserialization). The custom ``biped_msgs`` types are
registered in the typestore from their ``.msg`` files (``get_types_from_msg``), so their definitions and
RIHS01 hashes are stored in the bag, which makes a bag self-describing.
"""

from __future__ import annotations

import os
import shutil
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import yaml
from biped_core.config import param
from biped_core.validate import Refusal, cdr_stamp
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

ROSBAG2_VERSION: Final = 9  # the metadata version of Jazzy's rosbag2
OPEN_DIR = ".open"


# Every topic of the graph (docs/DESIGN.md) and its type: what the recorder records by default.
GRAPH_TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/posture_cmd": "geometry_msgs/msg/Vector3",
    "/cmd_vel_stamped": "geometry_msgs/msg/TwistStamped",
    "/posture_cmd_stamped": "geometry_msgs/msg/Vector3Stamped",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/imu": "sensor_msgs/msg/Imu",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/ground_truth/foot_contact": "biped_msgs/msg/FootContacts",
    "/state_estimate": "biped_msgs/msg/BipedState",
    "/foot_wrenches": "biped_msgs/msg/FootWrenches",
    "/gait_state": "biped_msgs/msg/GaitState",
    "/joint_command": "biped_msgs/msg/JointCommand",
    "/mpc/diagnostics": "biped_msgs/msg/MpcDiagnostics",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/sim/events": "std_msgs/msg/String",
}


# Topics whose publisher keeps its history for late subscribers (transient local: the runner's stamped
# commands, published before the recorder has matched): the recorder subscribes to them transient local too.
TRANSIENT_LOCAL_TOPICS: frozenset[str] = frozenset({"/cmd_vel_stamped", "/posture_cmd_stamped"})


@dataclass(frozen=True)
class RecorderConfig:
    """recorder_node's parameters."""

    bag_path: str = param("", "", "output bag folder ('' = ./bag_<wall time>)")
    topics: tuple[str, ...] = param(tuple(GRAPH_TOPICS), "", "topics to record: 'name' or "
                                    "'name:pkg/msg/Type' (default: every topic of the graph)")
    segment_seconds: float = param(2.0, "s", "sim time per MCAP segment (a SIGKILL loses at most the open "
                                   "one)")
    segment_wall_seconds: float = param(2.0, "s wall", "wall time per MCAP segment at most")
    custom_data: str = param("", "", "JSON object stored as the bag metadata's custom_data")
    reliable: bool = param(True, "", "reliable (true) or best-effort subscriptions")
    depth: int = param(20000, "messages", "subscription queue depth: 20 s of a 1 kHz topic, so a recorder "
                       "that falls behind for a while loses nothing")

    def __post_init__(self) -> None:
        if not self.segment_seconds > 0 or not self.segment_wall_seconds > 0 or self.depth < 1:
            raise ValueError("recorder_node: segment_seconds, segment_wall_seconds > 0, depth >= 1 needed")


class BagError(RuntimeError):
    """A bag cannot be written or read."""


def find_msg_dirs(package: str = "biped_msgs") -> list[Path]:
    """Directories holding ``<package>``'s ``.msg`` files: ``$BIPED_MSGS_DIR``, every
    ``$AMENT_PREFIX_PATH/share/<package>/msg``, and ``src/<package>/msg`` of the source tree this file is
    in."""
    out: list[Path] = []
    if env := os.environ.get("BIPED_MSGS_DIR"):
        out.append(Path(env))
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            out.append(Path(prefix) / "share" / package / "msg")
    for parent in Path(__file__).resolve().parents:
        out.append(parent / "src" / package / "msg")
    return [p for p in dict.fromkeys(out) if p.is_dir() and any(p.glob("*.msg"))]


def make_typestore(msg_dirs: Iterable[Path] | None = None, package: str = "biped_msgs") -> Typestore:
    """The Jazzy typestore plus every ``<package>/msg/*.msg`` of the first directory found."""
    store = get_typestore(Stores.ROS2_JAZZY)
    dirs = list(msg_dirs) if msg_dirs is not None else find_msg_dirs(package)
    if not dirs:
        warnings.warn(f"bagio: no .msg files of {package} found; its types cannot be written", stacklevel=2)
        return store
    types: dict[str, Any] = {}
    for f in sorted(Path(dirs[0]).glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"{package}/msg/{f.stem}"))
    store.register(types)
    return store


def normalize_type(msgtype: str) -> str:
    """'std_msgs/String' or 'std_msgs/msg/String' -> 'std_msgs/msg/String'."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return msgtype


@dataclass(frozen=True)
class _Topic:
    name: str
    msgtype: str


class SegmentedBagWriter:
    """Write a rosbag2 folder of MCAP segments (layout in the module docstring).

    Usage::

        with SegmentedBagWriter("out/bag", segment_seconds=2.0) as w:
            w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
            w.write("/clock", t_ns, cdr_bytes)

    segment_seconds: s of message time per segment (> 0). The caller's timestamps should be roughly
    monotonic; a segment rolls when a message is ``segment_seconds`` past the segment's first message.
    """

    def __init__(self, path: str | Path, segment_seconds: float = 2.0, typestore: Typestore | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        if not segment_seconds > 0.0:
            raise BagError(f"segment_seconds = {segment_seconds!r} must be > 0")
        self.path = Path(path)
        if self.path.exists() and any(self.path.iterdir()):
            raise BagError(f"{self.path} exists and is not empty; not overwriting")
        self.segment_ns = int(segment_seconds * 1e9)
        self.typestore = typestore or make_typestore()
        self.custom_data: dict[str, str] = dict(custom_data or {})
        self.topics: dict[str, _Topic] = {}
        self._writer: Writer | None = None
        self._conns: dict[str, Any] = {}
        self._seg_index = 0
        self._seg_start: int | None = None
        self._seg_count = 0
        self._closed: list[dict[str, Any]] = []  # per closed segment: its rosbag2 metadata
        self._is_open = False

    # -- API --------------------------------------------------------------------------------------------
    def open(self) -> SegmentedBagWriter:
        self.path.mkdir(parents=True, exist_ok=True)
        (self.path / OPEN_DIR).mkdir(exist_ok=True)
        self._is_open = True
        return self

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare a topic (before writing to it). msgtype: 'pkg/msg/Name' (or 'pkg/Name')."""
        msgtype = normalize_type(msgtype)
        if msgtype not in self.typestore.fielddefs:
            raise BagError(f"{topic}: message type {msgtype!r} is not in the typestore")
        old = self.topics.get(topic)
        if old is not None:
            if old.msgtype != msgtype:
                raise BagError(f"{topic}: already added with type {old.msgtype}, not {msgtype}")
            return
        self.topics[topic] = _Topic(topic, msgtype)
        if self._writer is not None:
            self._add_conn(topic, msgtype)

    def write(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized (CDR) message with timestamp t_ns (ns)."""
        if not self._is_open:
            raise BagError("SegmentedBagWriter is not open")
        if topic not in self.topics:
            raise BagError(f"{topic}: add_topic() first")
        t_ns = int(t_ns)
        seg_start = self._seg_start
        if self._writer is not None and seg_start is not None and t_ns - seg_start >= self.segment_ns:
            self.roll()
        if self._writer is None:
            self._start_segment()
        if self._seg_start is None:
            self._seg_start = t_ns
        self._writer.write(self._conns[topic], t_ns, bytes(data))  # type: ignore[union-attr]
        self._seg_count += 1

    def set_custom_data(self, key: str, value: str) -> None:
        """A string stored in metadata.yaml's custom_data (of the whole bag, from the next segment close)."""
        self.custom_data[key] = str(value)

    def roll(self) -> None:
        """Close the open segment now (if it holds messages); the next write starts a new one."""
        if self._writer is None or self._seg_count == 0:
            return
        self._close_segment()

    def close(self) -> None:
        """Close the open segment and write the final metadata.yaml."""
        if not self._is_open:
            return
        if self._writer is not None and (self._seg_count or not self._closed):
            self._close_segment()
        elif self._writer is not None:
            self._writer.abort()
            shutil.rmtree(self._open_dir(self._seg_index), ignore_errors=True)
            self._writer = None
        if not self._closed:  # nothing ever written: an empty but valid bag
            self._start_segment()
            self._close_segment()
        shutil.rmtree(self.path / OPEN_DIR, ignore_errors=True)
        self._is_open = False

    def __enter__(self) -> SegmentedBagWriter:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def closed_segments(self) -> int:
        return len(self._closed)

    # -- internals --------------------------------------------------------------------------------------
    def _file_name(self, i: int) -> str:
        return f"{self.path.name}_{i}"

    def _open_dir(self, i: int) -> Path:
        return self.path / OPEN_DIR / self._file_name(i)

    def _add_conn(self, topic: str, msgtype: str) -> None:
        assert self._writer is not None
        self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self.typestore)

    def _start_segment(self) -> None:
        w = Writer(self._open_dir(self._seg_index), version=ROSBAG2_VERSION,
                   storage_plugin=StoragePlugin.MCAP)
        w.open()
        self._writer = w
        self._conns = {}
        for tp in self.topics.values():
            self._add_conn(tp.name, tp.msgtype)
        self._seg_start = None
        self._seg_count = 0

    def _close_segment(self) -> None:
        assert self._writer is not None
        for k, v in self.custom_data.items():
            self._writer.set_custom_data(k, v)
        self._writer.close()
        self._writer = None
        src = self._open_dir(self._seg_index)
        meta = yaml.safe_load((src / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        name = f"{self._file_name(self._seg_index)}.mcap"
        os.replace(src / name, self.path / name)
        shutil.rmtree(src, ignore_errors=True)
        self._closed.append(meta)
        self._seg_index += 1
        self._write_metadata()

    def _write_metadata(self) -> None:
        segs = self._closed
        topics: dict[str, dict[str, Any]] = {}
        for seg in segs:
            for tw in seg["topics_with_message_count"]:
                name = tw["topic_metadata"]["name"]
                if name not in topics:
                    topics[name] = {"topic_metadata": tw["topic_metadata"], "message_count": 0}
                topics[name]["message_count"] += tw["message_count"]
        with_msgs = [s for s in segs if s["message_count"]]
        start = min((s["starting_time"]["nanoseconds_since_epoch"] for s in with_msgs), default=0)
        end = max((s["starting_time"]["nanoseconds_since_epoch"] + s["duration"]["nanoseconds"]
                   for s in with_msgs), default=0)
        info = {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [s["relative_file_paths"][0] for s in segs],
            "duration": {"nanoseconds": max(0, end - start)},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(s["message_count"] for s in segs),
            "topics_with_message_count": list(topics.values()),
            "compression_format": "",
            "compression_mode": "",
            "files": [f for s in segs for f in s["files"]],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": "rosbags",
        }
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
        os.replace(tmp, self.path / "metadata.yaml")


# -- reading ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BagInfo:
    """What :func:`bag_info` finds. counts: topic -> messages; types: topic -> msgtype; start/end: ns."""

    path: Path
    files: tuple[str, ...]
    counts: dict[str, int]
    types: dict[str, str]
    start_ns: int
    end_ns: int
    custom_data: dict[str, str]
    unclosed: tuple[str, ...]


def _unclosed(path: Path) -> tuple[str, ...]:
    od = path / OPEN_DIR
    return tuple(sorted(p.name for p in od.iterdir())) if od.is_dir() else ()


def bag_info(path: str | Path) -> BagInfo:
    """Summary of a bag from its metadata.yaml (closed segments only)."""
    path = Path(path)
    mp = path / "metadata.yaml"
    if not mp.exists():
        raise BagError(f"{path}: no metadata.yaml (no closed segment yet, or not a rosbag2 folder)")
    info = yaml.safe_load(mp.read_text())["rosbag2_bagfile_information"]
    start = info["starting_time"]["nanoseconds_since_epoch"]
    twm = info["topics_with_message_count"]
    return BagInfo(
        path=path,
        files=tuple(info["relative_file_paths"]),
        counts={x["topic_metadata"]["name"]: x["message_count"] for x in twm},
        types={x["topic_metadata"]["name"]: x["topic_metadata"]["type"] for x in twm},
        start_ns=start,
        end_ns=start + info["duration"]["nanoseconds"],
        custom_data=dict(info.get("custom_data") or {}),
        unclosed=_unclosed(path),
    )


def read_bag(path: str | Path, topics: Sequence[str] | None = None, typestore: Typestore | None = None,
             raw: bool = False) -> dict[str, list[tuple[float, Any]]]:
    """Read a bag folder: topic -> [(t s, message)] in timestamp order (messages deserialized with rosbags,
    or the CDR bytes with ``raw=True``). Only closed segments are read; an unclosed leftover segment (a
    recorder killed with SIGKILL) is skipped with a warning. A folder with no closed segment yet gives {}
    (with a warning). topics: only these (None = all)."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if uc := _unclosed(path):
        warnings.warn(f"{path}: skipping unclosed segment(s) {list(uc)} (recorder killed?); "
                      "their messages are lost", stacklevel=2)
    if not (path / "metadata.yaml").exists():
        if uc:
            warnings.warn(f"{path}: no closed segment yet, nothing to read", stacklevel=2)
            return {}
        raise BagError(f"{path}: no metadata.yaml: not a rosbag2 folder")
    store = typestore or make_typestore()
    out: dict[str, list[tuple[float, Any]]] = {}
    with AnyReader([path], default_typestore=store) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for c in conns:
            out.setdefault(c.topic, [])
        if not conns:
            return out
        undecodable: dict[str, int] = {}
        for conn, t_ns, data in reader.messages(connections=conns):
            msg: Any
            if raw:
                msg = data
            else:
                try:
                    msg = reader.deserialize(data, conn.msgtype)
                except Exception:  # noqa: BLE001 (rosbags raises several kinds on truncated CDR)
                    undecodable[conn.topic] = undecodable.get(conn.topic, 0) + 1
                    continue
            out[conn.topic].append((t_ns * 1e-9, msg))
    if undecodable:
        warnings.warn(f"{path}: skipped messages that do not deserialize (recorded as received): "
                      f"{undecodable}", stacklevel=2)
    return out


# -- the recorder's core (the node only adds subscriptions) -----------------------------------------------
def starts_with_stamp(typestore: Typestore, msgtype: str) -> bool:
    """True if the CDR of msgtype begins with a builtin_interfaces/Time (a std_msgs/Header first, or a
    Time first, as rosgraph_msgs/Clock)."""
    fields = typestore.fielddefs[normalize_type(msgtype)][1]
    if not fields:
        return False
    _, (kind, ref) = fields[0]
    name = ref[0] if isinstance(ref, tuple) else ref
    return name in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")


def cdr_stamp_ns(data: bytes | memoryview) -> int | None:
    """ns of the Time at the start of a CDR message (after the 4-byte encapsulation header); None when
    the bytes do not hold one (too short, not CDR) or it is no valid time (negative sec, nanosec >= 1e9)."""
    stamp = cdr_stamp(data, "header")
    if isinstance(stamp, Refusal):
        return None
    sec, nsec = stamp
    if sec < 0 or not 0 <= nsec < 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nsec


MAX_STAMP_LEAD_NS = 60 * 1_000_000_000  # ns: a header stamp further ahead of /clock is logged at /clock


class StampedRecorder:
    """Timestamps incoming serialized messages in simulated time and writes them to a
    :class:`SegmentedBagWriter`.

    Timestamp of a message: its header stamp (or a Clock's time) when its type starts with one, otherwise
    the latest /clock received (0 before the first). Messages are written as they come, every one of them:
    a header stamp that cannot be a log time (bytes too short to hold one, a negative sec, nanosec >= 1e9,
    or more than `max_lead_ns` ahead of the latest /clock) is logged at the latest /clock instead and
    counted in `odd_stamps` (per topic); a message too short to hold its stamp also in `unparsable`.
    """

    def __init__(self, writer: SegmentedBagWriter, clock_topic: str = "/clock",
                 max_lead_ns: int = MAX_STAMP_LEAD_NS) -> None:
        self.writer = writer
        self.clock_topic = clock_topic
        self.max_lead_ns = int(max_lead_ns)
        self.latest_clock_ns = 0
        self._stamped: dict[str, bool] = {}
        self.counts: dict[str, int] = {}
        self.odd_stamps: dict[str, int] = {}
        self.unparsable: dict[str, int] = {}

    def add_topic(self, topic: str, msgtype: str) -> None:
        self.writer.add_topic(topic, msgtype)
        self._stamped[topic] = starts_with_stamp(self.writer.typestore, msgtype)
        self.counts.setdefault(topic, 0)

    def _log_time(self, data: bytes | memoryview) -> int | None:
        """The header stamp of `data` (ns) if it can be its log time, else None."""
        t_ns = cdr_stamp_ns(data)
        return t_ns if t_ns is not None and t_ns <= self.latest_clock_ns + self.max_lead_ns else None

    def on_clock(self, data: bytes | memoryview) -> None:
        """A /clock message (recorded or not): advances the fallback time (an odd one does not)."""
        t_ns = self._log_time(data)
        if t_ns is not None:
            self.latest_clock_ns = max(self.latest_clock_ns, t_ns)

    def on_message(self, topic: str, data: bytes | memoryview) -> int:
        """Write one message; returns the timestamp used (ns)."""
        if topic == self.clock_topic:
            self.on_clock(data)
        t_ns = self.latest_clock_ns
        if self._stamped[topic]:
            stamp = self._log_time(data)
            if stamp is not None:
                t_ns = stamp
            else:
                self.odd_stamps[topic] = self.odd_stamps.get(topic, 0) + 1
                if isinstance(cdr_stamp(data, "header"), Refusal):
                    self.unparsable[topic] = self.unparsable.get(topic, 0) + 1
        self.writer.write(topic, t_ns, data)
        self.counts[topic] += 1
        return t_ns

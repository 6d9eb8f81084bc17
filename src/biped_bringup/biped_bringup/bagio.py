"""Segmented rosbag2 (MCAP) bags as rosbag2 Jazzy writes them, and reading them with ``rosbags``. No rclpy.

Layout of a bag directory ``DIR`` written by :class:`SegmentedBagWriter`::

    DIR/metadata.yaml        rosbag2 metadata (version 9, storage mcap, ros_distro jazzy) listing the CLOSED
                             segments only; rewritten atomically (tmp file + rename) each time one closes
    DIR/DIR_0.mcap           closed segments, each a complete MCAP file (bagmcap.McapWriter) with footer and
    DIR/DIR_1.mcap           summary, in time order (the naming of a natively split rosbag2)
    ...
    DIR/.open/DIR_<n>.mcap   the segment being written; moved to DIR/ when it closes

``DIR`` is one ordinary multi-file rosbag2: ``ros2 bag info`` / ``ros2 bag play`` read it on a native
install, ``rosbags`` (``read_bag`` here) and ``mcap`` + ``mcap-ros2-support`` too
(tests/test_recorder_system.py checks it with the latter). What a Jazzy
``ros2 bag record --use-sim-time -s mcap`` writes, and so does this writer (rosbag2 sources: rosbag2_cpp
SequentialWriter, rosbag2_storage yaml.hpp/qos.cpp, rosbag2_storage_mcap mcap_storage.cpp):

- log time of a message = the recorder's clock when it received it (sim time: the newest /clock; see
  :class:`StampedRecorder`); publish time = the publisher's DDS source timestamp (wall clock). Messages are
  written in non-decreasing log time (the writer holds an earlier time at the last one written, counted in
  ``SegmentedBagWriter.clamped``), so no segment overlaps the next and ``ros2 bag play``, which reads the
  files in ``relative_file_paths`` order, replays them in recording order.
- a segment rolls when a message's log time is ``segment_seconds`` or more past the segment's first message
  (sim time only): a process killed with SIGKILL loses at most the open segment; the closed ones stay listed
  in ``metadata.yaml`` and readable. :func:`read_bag` warns about an unclosed leftover in ``.open/``.
- metadata.yaml: ``starting_time`` = the first log time (ns since the epoch of sim time: a sim that starts
  at 0 shows 1970-01-01, as a Jazzy recorder with use_sim_time shows it), ``duration`` = last - first log
  time, ``files`` per segment likewise, ``offered_qos_profiles`` per topic as a YAML list (one profile per
  publisher found by the topic's first message, :class:`Qos`), ``type_description_hash`` (RIHS01),
  ``ros_distro: jazzy``.
- MCAP: profile ``ros2``; per type a ``ros2msg`` schema (the concatenated .msg definitions); per topic a
  ``cdr`` channel whose metadata holds ``offered_qos_profiles`` (the YAML text rosbag2 writes) and
  ``topic_type_hash``; sequence 0; chunks uncompressed; a ``rosbag2`` metadata record holding the
  bag's serialized metadata as of the segment's close.

A message whose CDR does not deserialize is stored as received; :func:`read_bag` skips it with a warning.
Data are written as the serialized CDR bytes received (no deserialization). The custom ``biped_msgs`` types
are registered in the typestore from their ``.msg`` files (``get_types_from_msg``), so their definitions and
RIHS01 hashes are stored in the bag, which makes a bag self-describing.
"""

from __future__ import annotations

import os
import shutil
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import yaml
from biped_core.config import param
from biped_core.validate import Refusal, cdr_stamp
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from biped_bringup.bagmcap import CHUNK_SIZE, McapWriter

ROSBAG2_VERSION: Final = 9  # the metadata version of Jazzy's rosbag2
ROS_DISTRO: Final = "jazzy"  # what a Jazzy recorder writes (its $ROS_DISTRO); the wheels are Jazzy's
OPEN_DIR = ".open"
LIBRARY: Final = "biped_bringup.bagio"  # the MCAP header's library field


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
    "/foot_switches": "biped_msgs/msg/FootSwitches",  # only with foot_switches (shared parameter)
    "/state_estimate": "biped_msgs/msg/BipedState",
    "/foot_wrenches": "biped_msgs/msg/FootWrenches",
    "/gait_state": "biped_msgs/msg/GaitState",
    "/joint_command": "biped_msgs/msg/JointCommand",
    "/mpc/diagnostics": "biped_msgs/msg/MpcDiagnostics",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/sim/events": "std_msgs/msg/String",
    # the robot model and its frames (sim_node, biped_ros.frames): a replayed bag draws the robot
    "/robot_description": "std_msgs/msg/String",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
}


# Topics whose publisher keeps its history for late subscribers (transient local: the runner's stamped
# commands, published before the recorder has matched; the latched robot model and static frames): the
# recorder subscribes to them transient local too.
TRANSIENT_LOCAL_TOPICS: frozenset[str] = frozenset({"/cmd_vel_stamped", "/posture_cmd_stamped",
                                                    "/robot_description", "/tf_static"})


@dataclass(frozen=True)
class RecorderConfig:
    """recorder_node's parameters."""

    bag_path: str = param("", "", "output bag folder ('' = ./bag_<wall time>)")
    topics: tuple[str, ...] = param(tuple(GRAPH_TOPICS), "", "topics to record: 'name' or "
                                    "'name:pkg/msg/Type' (default: every topic of the graph)")
    segment_seconds: float = param(2.0, "s", "sim time (log time) per MCAP segment; a SIGKILL leaves the "
                                   "open one to biped bag-recover")
    custom_data: str = param("", "", "JSON object stored as the bag metadata's custom_data")
    reliable: bool = param(True, "", "reliable (true) or best-effort subscriptions")
    depth: int = param(20000, "messages", "subscription queue depth: 20 s of a 1 kHz topic, so a recorder "
                       "that falls behind for a while loses nothing")
    chunk_bytes: int = param(CHUNK_SIZE, "bytes", "records per MCAP chunk; each full chunk goes to disk, "
                             "so a SIGKILL loses the chunk in memory (biped bag-recover closes the rest)")
    take_period: float = param(0.01, "s", "wall time the recorder sleeps between two takes of its queues: "
                               "it takes them in batches instead of waking for every message (0: wake for "
                               "each); must stay far below depth messages of a 1 kHz topic")

    def __post_init__(self) -> None:
        if not self.segment_seconds > 0 or self.depth < 1 or self.chunk_bytes < 1:
            raise ValueError("recorder_node: segment_seconds > 0, depth >= 1 and chunk_bytes >= 1 needed")
        if not 0.0 <= self.take_period <= 0.5 * self.depth * 1e-3:
            raise ValueError(f"recorder_node: take_period {self.take_period} s must be in [0, depth/2 ms = "
                             f"{0.5 * self.depth * 1e-3} s] (half the queue of a 1 kHz topic)")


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


INFINITE_NS: Final = 2**63 - 1  # ns: RMW_DURATION_INFINITE ({sec: 9223372036, nsec: 854775807})


@dataclass(frozen=True)
class Qos:
    """One publisher's offered QoS profile, as rosbag2 Jazzy stores it (rosbag2_storage qos.cpp, version 9):
    the policies by their rmw names (``rmw_qos_*_policy_to_str``, 'unknown' for UNKNOWN), durations in ns.
    What DDS discovery reports of a remote publisher (what ``get_publishers_info_by_topic`` gives and so what
    a Jazzy recorder writes) has history 'unknown' and depth 0: Fast DDS does not announce them."""

    history: str = "unknown"  # keep_last | keep_all | system_default | unknown
    depth: int = 0  # messages (keep_last)
    reliability: str = "reliable"  # reliable | best_effort | system_default | best_available | unknown
    durability: str = "volatile"  # volatile | transient_local | system_default | best_available | unknown
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"  # automatic | manual_by_topic | system_default | best_available | unknown
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def as_yaml(self) -> dict[str, Any]:
        """The YAML mapping of convert<rclcpp::QoS>::encode(qos, 9), in its key order."""
        def t(ns: int) -> dict[str, int]:
            return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

        return {"history": self.history, "depth": self.depth, "reliability": self.reliability,
                "durability": self.durability, "deadline": t(self.deadline_ns),
                "lifespan": t(self.lifespan_ns),
                "liveliness": self.liveliness,
                "liveliness_lease_duration": t(self.liveliness_lease_duration_ns),
                "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions}


def qos_yaml_text(profiles: Sequence[Qos]) -> str:
    """The ``offered_qos_profiles`` string of an MCAP channel: rosbag2's serialize_rclcpp_qos_vector
    (version 9), a YAML block sequence of :meth:`Qos.as_yaml` mappings ('[]' when empty)."""
    if not profiles:
        return "[]"
    return yaml.safe_dump([p.as_yaml() for p in profiles], sort_keys=False, default_flow_style=False).rstrip()


@dataclass
class _Topic:
    name: str
    msgtype: str
    msgdef: bytes  # the ros2msg schema: the concatenated .msg definitions
    type_hash: str  # RIHS01_<sha256 hex>
    offered_qos: tuple[Qos, ...] = ()
    count: int = 0  # messages in the closed segments
    fixed: bool = False  # offered_qos is in a channel: kept as it is (channels and metadata must agree)


@dataclass
class _Segment:
    """The segment being written: its MCAP writer, schema ids by type, channel ids by topic."""

    index: int
    mcap: McapWriter
    schemas: dict[str, int] = field(default_factory=dict)
    channels: dict[str, int] = field(default_factory=dict)
    first_ns: int | None = None


class SegmentedBagWriter:
    """Write a rosbag2 folder of MCAP segments (layout and format in the module docstring).

    Usage::

        with SegmentedBagWriter("out/bag", segment_seconds=2.0) as w:
            w.add_topic("/clock", "rosgraph_msgs/msg/Clock", offered_qos=[Qos(durability="volatile")])
            w.write("/clock", t_ns, cdr_bytes)

    segment_seconds: s of log time per segment (> 0). Log times (ns) must not decrease; one that does is
    written at the last log time written and counted in ``clamped``. A topic's channel is added to a segment
    at its first message there, with the offered QoS known then (:meth:`set_offered_qos`).
    on_segment_close: called before each segment closes (e.g. to update custom data).
    """

    def __init__(self, path: str | Path, segment_seconds: float = 2.0, typestore: Typestore | None = None,
                 custom_data: dict[str, str] | None = None,
                 on_segment_close: Callable[[], None] | None = None, chunk_size: int = CHUNK_SIZE) -> None:
        if not segment_seconds > 0.0:
            raise BagError(f"segment_seconds = {segment_seconds!r} must be > 0")
        if chunk_size < 1:
            raise BagError(f"chunk_size = {chunk_size!r} must be >= 1 byte")
        self.chunk_size = int(chunk_size)  # bytes of records per MCAP chunk (bagmcap.CHUNK_SIZE)
        self.path = Path(path)
        if self.path.exists() and any(self.path.iterdir()):
            raise BagError(f"{self.path} exists and is not empty; not overwriting")
        self.segment_ns = int(segment_seconds * 1e9)
        self.typestore = typestore or make_typestore()
        self.custom_data: dict[str, str] = dict(custom_data or {})
        self.on_segment_close = on_segment_close
        self.topics: dict[str, _Topic] = {}
        self.clamped = 0  # messages whose log time was earlier than the last one written
        self._last_ns = 0
        self._seg: _Segment | None = None
        self._seg_index = 0
        self._files: list[dict[str, Any]] = []  # per closed segment: its rosbag2 FileInformation
        self._is_open = False

    # -- API --------------------------------------------------------------------------------------------
    def open(self) -> SegmentedBagWriter:
        self.path.mkdir(parents=True, exist_ok=True)
        (self.path / OPEN_DIR).mkdir(exist_ok=True)
        self._is_open = True
        return self

    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[Qos] = ()) -> None:
        """Declare a topic (before writing to it). msgtype: 'pkg/msg/Name' (or 'pkg/Name')."""
        msgtype = normalize_type(msgtype)
        if msgtype not in self.typestore.fielddefs:
            raise BagError(f"{topic}: message type {msgtype!r} is not in the typestore")
        old = self.topics.get(topic)
        if old is not None:
            if old.msgtype != msgtype:
                raise BagError(f"{topic}: already added with type {old.msgtype}, not {msgtype}")
            return
        msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        self.topics[topic] = _Topic(topic, msgtype, msgdef.encode(), self.typestore.hash_rihs01(msgtype),
                                    tuple(offered_qos))

    def set_offered_qos(self, topic: str, profiles: Sequence[Qos]) -> bool:
        """The publishers' QoS profiles of `topic` (one per publisher), for its channels and metadata.yaml.
        Only until the topic's first message (its first channel); afterwards they stay as they are, as a
        Jazzy recorder keeps the profiles it found when it subscribed (readers such as rosbags match a
        file's channels to metadata.yaml by them). Returns whether they were taken."""
        tp = self.topics[topic]
        if tp.fixed:
            return False
        tp.offered_qos = tuple(profiles)
        return True

    def qos_fixed(self, topic: str) -> bool:
        """True once `topic`'s offered QoS can no longer change (it has a channel)."""
        return self.topics[topic].fixed

    def write(self, topic: str, t_ns: int, data: bytes | memoryview, publish_ns: int | None = None) -> int:
        """Write one serialized (CDR) message at log time t_ns (ns) with publish time publish_ns (ns; None:
        t_ns). Returns the log time written (t_ns, or the last one written if t_ns is earlier)."""
        if not self._is_open:
            raise BagError("SegmentedBagWriter is not open")
        tp = self.topics.get(topic)
        if tp is None:
            raise BagError(f"{topic}: add_topic() first")
        t = int(t_ns)
        if t < self._last_ns:
            self.clamped += 1
            t = self._last_ns
        seg = self._seg
        if seg is not None and seg.first_ns is not None and t - seg.first_ns >= self.segment_ns:
            self._close_segment()
            seg = None
        if seg is None:
            seg = self._start_segment()
        if seg.first_ns is None:
            seg.first_ns = t
        cid = seg.channels.get(topic)
        if cid is None:
            cid = self._add_channel(seg, tp)
        pub = t if publish_ns is None or publish_ns < 0 else int(publish_ns)
        seg.mcap.write(cid, t, pub, data)
        self._last_ns = t
        return t

    def set_custom_data(self, key: str, value: str) -> None:
        """A string stored in metadata.yaml's custom_data (of the whole bag, from the next segment close)."""
        self.custom_data[key] = str(value)

    def roll(self) -> None:
        """Close the open segment now (if it holds messages); the next write starts a new one."""
        if self._seg is not None and self._seg.mcap.message_count:
            self._close_segment()

    def close(self) -> None:
        """Close the open segment and write the final metadata.yaml."""
        if not self._is_open:
            return
        seg = self._seg
        if seg is not None and (seg.mcap.message_count or not self._files):
            self._close_segment()
        elif seg is not None:
            seg.mcap.abort()
            seg.mcap.path.unlink(missing_ok=True)
            self._seg = None
        if not self._files:  # nothing ever written: an empty but valid bag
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
        return len(self._files)

    # -- internals --------------------------------------------------------------------------------------
    def _file_name(self, i: int) -> str:
        return f"{self.path.name}_{i}.mcap"

    def _start_segment(self) -> _Segment:
        mcap = McapWriter(self.path / OPEN_DIR / self._file_name(self._seg_index), profile="ros2",
                          library=LIBRARY, chunk_size=self.chunk_size)
        self._seg = _Segment(self._seg_index, mcap)
        return self._seg

    def _add_channel(self, seg: _Segment, tp: _Topic) -> int:
        sid = seg.schemas.get(tp.msgtype)
        if sid is None:
            sid = seg.schemas[tp.msgtype] = seg.mcap.add_schema(tp.msgtype, "ros2msg", tp.msgdef)
        tp.fixed = True
        cid = seg.channels[tp.name] = seg.mcap.add_channel(
            tp.name, "cdr", sid, {"offered_qos_profiles": qos_yaml_text(tp.offered_qos),
                                  "topic_type_hash": tp.type_hash})
        return cid

    def _close_segment(self) -> None:
        seg = self._seg
        assert seg is not None
        if self.on_segment_close is not None:
            self.on_segment_close()
        m = seg.mcap
        for topic, cid in seg.channels.items():
            self.topics[topic].count += m.channel_message_counts[cid]
        name = self._file_name(seg.index)
        self._files.append(segment_entry(name, m))
        info = self._metadata()
        m.add_metadata("rosbag2", {"serialized_metadata": dump_metadata(info)})
        m.finish()
        os.replace(m.path, self.path / name)
        self._seg = None
        self._seg_index += 1
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(dump_metadata({"rosbag2_bagfile_information": info}))
        os.replace(tmp, self.path / "metadata.yaml")

    def _metadata(self) -> dict[str, Any]:
        """rosbag2 BagMetadata of the closed segments (bag_metadata)."""
        topics = [{"topic_metadata": {"name": tp.name, "type": tp.msgtype, "serialization_format": "cdr",
                                      "offered_qos_profiles": [q.as_yaml() for q in tp.offered_qos],
                                      "type_description_hash": tp.type_hash},
                   "message_count": tp.count} for tp in self.topics.values()]
        return bag_metadata(self._files, topics, dict(self.custom_data) or None)


# libyaml's emitter where PyYAML has it: a bag's metadata (some 15 KB) in 3.5 ms instead of 17.5 (pure
# Python), twice per segment close, which a recorder in the sim's process (sim_container) does between two
# steps; the same data (it may fold long strings at other places)
_METADATA_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def dump_metadata(info: Any) -> str:
    """YAML text of rosbag2 metadata (a segment's "rosbag2" record, metadata.yaml), keys in their order."""
    return yaml.dump(info, Dumper=_METADATA_DUMPER, sort_keys=False)


def segment_entry(name: str, mcap: McapWriter) -> dict[str, Any]:
    """rosbag2 FileInformation of the segment file `name` written by `mcap`: its time range and count."""
    return {"path": name, "starting_time": {"nanoseconds_since_epoch": mcap.message_start_time},
            "duration": {"nanoseconds": mcap.message_end_time - mcap.message_start_time},
            "message_count": mcap.message_count}


def bag_metadata(files: Sequence[dict[str, Any]], topics: Sequence[dict[str, Any]],
                 custom_data: dict[str, str] | None) -> dict[str, Any]:
    """rosbag2 BagMetadata (convert<BagMetadata>::encode's keys and order) of the segment entries `files`
    (path, starting_time, duration, message_count) and the topic entries `topics` (topic_metadata,
    message_count)."""
    with_msgs = [f for f in files if f["message_count"]]
    start = min((f["starting_time"]["nanoseconds_since_epoch"] for f in with_msgs), default=0)
    end = max((f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
               for f in with_msgs), default=0)
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f["message_count"] for f in files),
        "topics_with_message_count": list(topics),
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": list(files),
        "custom_data": custom_data,
        "ros_distro": ROS_DISTRO,
    }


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
                      f"`biped bag-recover {path}` closes them", stacklevel=2)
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


MAX_STAMP_LEAD_NS = 60 * 1_000_000_000  # ns: a /clock or header stamp further ahead of /clock is odd
PRECLOCK_MAX = 10_000  # messages held until the first /clock (then written at 0, as rosbag2 does)


class StampedRecorder:
    """Writes incoming serialized messages to a :class:`SegmentedBagWriter` with the log time a Jazzy
    ``ros2 bag record --use-sim-time`` gives them: the sim time at which the recorder received the message,
    i.e. the newest /clock received before it (ns). Header stamps stay inside the messages, untouched.

    - /clock: each valid one (a Time: sec >= 0, nanosec < 1e9) that is newer than the newest, and at most
      `max_lead_ns` ahead of it, becomes the newest (a /clock message is logged at its own time). An older
      one leaves the time as it is (log times never decrease); an unparsable or far-ahead one is odd
      (counted in ``odd_stamps['/clock']`` when recorded) and ignored.
    - messages received before the first /clock are held (up to `preclock_max`) and written at the first
      /clock's time when it comes (at :meth:`flush` time without one: 0). Past `preclock_max` held messages
      (no /clock on the graph) they and every later one until a /clock are written at 0, what rosbag2 writes
      before its first /clock. A sim that starts at 0 gets the same bag both ways.
    - every message is written: nothing about its content can stop the recording. A header stamp that
      could not be a sim time of this run (bytes too short to hold one, a negative sec, nanosec >= 1e9, or
      more than `max_lead_ns` ahead of the newest /clock) is counted per topic in ``odd_stamps`` (a message
      too short to hold its stamp also in ``unparsable``); it does not affect the log time.
    """

    def __init__(self, writer: SegmentedBagWriter, clock_topic: str = "/clock",
                 max_lead_ns: int = MAX_STAMP_LEAD_NS, preclock_max: int = PRECLOCK_MAX) -> None:
        self.writer = writer
        self.clock_topic = clock_topic
        self.max_lead_ns = int(max_lead_ns)
        self.preclock_max = int(preclock_max)
        self.clock_ns: int | None = None  # the newest /clock (ns), None before the first
        self._held: list[tuple[str, bytes | memoryview, int | None]] = []  # (topic, data, publish ns)
        self._unclocked = False  # preclock_max passed: write at 0 until a /clock comes
        self.preclock = 0  # messages received before the first /clock
        self._stamped: dict[str, bool] = {}
        self.counts: dict[str, int] = {}
        self.odd_stamps: dict[str, int] = {}
        self.unparsable: dict[str, int] = {}

    @property
    def latest_clock_ns(self) -> int:
        """The newest /clock (ns; 0 before the first)."""
        return self.clock_ns or 0

    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[Qos] = ()) -> None:
        self.writer.add_topic(topic, msgtype, offered_qos)
        self._stamped[topic] = starts_with_stamp(self.writer.typestore, msgtype)
        self.counts.setdefault(topic, 0)

    def _plausible(self, t_ns: int | None) -> bool:
        return t_ns is not None and t_ns <= self.latest_clock_ns + self.max_lead_ns

    def on_clock(self, data: bytes | memoryview) -> None:
        """A /clock message (recorded or not): advances the log time (module docstring)."""
        t_ns = cdr_stamp_ns(data)
        if t_ns is None:
            return
        if self.clock_ns is None:
            self.clock_ns = t_ns
            self._release(t_ns)
        elif self.clock_ns < t_ns <= self.clock_ns + self.max_lead_ns:
            self.clock_ns = t_ns

    def on_message(self, topic: str, data: bytes | memoryview, publish_ns: int | None = None) -> int | None:
        """Write (or hold, before the first /clock) one message; returns its log time (ns; None: held).
        publish_ns: the publisher's source timestamp (ns), the MCAP publish time."""
        if topic == self.clock_topic:
            self.on_clock(data)
        if self._stamped[topic] and not self._plausible(cdr_stamp_ns(data)):
            self.odd_stamps[topic] = self.odd_stamps.get(topic, 0) + 1
            if isinstance(cdr_stamp(data, "header"), Refusal):
                self.unparsable[topic] = self.unparsable.get(topic, 0) + 1
        self.counts[topic] += 1
        if self.clock_ns is None:
            self.preclock += 1
            if not self._unclocked:
                if len(self._held) < self.preclock_max:
                    self._held.append((topic, data, publish_ns))
                    return None
                self._unclocked = True
                self._release(0)
            return self.writer.write(topic, 0, data, publish_ns)
        return self.writer.write(topic, self.clock_ns, data, publish_ns)

    def flush(self) -> None:
        """Write the held messages (at 0: no /clock came); before closing the writer."""
        self._release(0)

    def _release(self, t_ns: int) -> None:
        held, self._held = self._held, []
        for topic, data, pub in held:
            self.writer.write(topic, t_ns, data, pub)

"""bagmcap.McapWriter: the files it writes read back with the mcap library (indexed and in file order, CRCs
checked), across many chunks, with metadata records, and when empty."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from biped_bringup.bagmcap import MAGIC, McapWriter
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader


def write_file(path: Path, n: int, chunk_size: int = 4096) -> McapWriter:
    w = McapWriter(path, profile="ros2", library="test", chunk_size=chunk_size)
    s1 = w.add_schema("std_msgs/msg/String", "ros2msg", b"string data")
    a = w.add_channel("/a", "cdr", s1, {"offered_qos_profiles": "[]", "topic_type_hash": "RIHS01_00"})
    b = w.add_channel("/b", "cdr", s1)
    for k in range(n):
        w.write(a if k % 3 else b, 1000 + 10 * k, 5 * k, struct.pack("<I", k) + bytes(k % 50))
    w.add_metadata("rosbag2", {"serialized_metadata": "version: 9\n"})
    w.finish()
    return w


def test_indexed_and_streamed_reads_agree(tmp_path: Path) -> None:
    p = tmp_path / "f.mcap"
    w = write_file(p, 3000)
    assert (w.message_count, w.message_start_time, w.message_end_time) == (3000, 1000, 1000 + 10 * 2999)
    with open(p, "rb") as f:
        r = make_reader(f, validate_crcs=True)
        assert (r.get_header().profile, r.get_header().library) == ("ros2", "test")
        s = r.get_summary()
        assert s is not None and s.statistics is not None
        st = s.statistics
        assert (st.message_count, st.schema_count, st.channel_count, st.metadata_count) == (3000, 1, 2, 1)
        assert st.channel_message_counts == {1: 2000, 2: 1000}
        assert (st.message_start_time, st.message_end_time) == (1000, 1000 + 10 * 2999)
        assert len(s.chunk_indexes) == st.chunk_count > 10  # many chunks
        assert s.channels[1].metadata == {"offered_qos_profiles": "[]", "topic_type_hash": "RIHS01_00"}
        assert s.channels[2].metadata == {}
        for order in (True, False):  # through the chunk/message indexes, and in file order
            got = [(c.topic, m.log_time, m.publish_time, struct.unpack_from("<I", m.data)[0], len(m.data))
                   for _, c, m in r.iter_messages(log_time_order=order)]
            want = [("/a" if k % 3 else "/b", 1000 + 10 * k, 5 * k, k, 4 + k % 50) for k in range(3000)]
            assert got == want
        sub = [m.log_time for _, _, m in r.iter_messages(topics=["/b"], starting_at=2000, ending_before=3000)]
        assert sub == [1000 + 10 * k for k in range(3000) if k % 3 == 0 and 2000 <= 1000 + 10 * k < 3000]
        assert [(m.name, m.metadata) for m in r.iter_metadata()] == [
            ("rosbag2", {"serialized_metadata": "version: 9\n"})]
    with open(p, "rb") as f:  # record by record, as a streaming reader (no index) sees it
        kinds = [type(rec).__name__ for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records]
    assert kinds[0] == "Header" and kinds[-1] == "Footer" and kinds.count("Message") == 3000
    assert kinds.index("Schema") < kinds.index("Channel") < kinds.index("Message")


def test_empty_file_and_bad_use(tmp_path: Path) -> None:
    p = tmp_path / "e.mcap"
    McapWriter(p).finish()
    assert p.read_bytes()[:8] == MAGIC and p.read_bytes()[-8:] == MAGIC
    with open(p, "rb") as f:
        r = make_reader(f, validate_crcs=True)
        assert list(r.iter_messages()) == []
        s = r.get_summary()
        assert s is not None and s.statistics is not None and s.statistics.message_count == 0
    w = McapWriter(tmp_path / "x.mcap")
    with pytest.raises(ValueError, match="channel id 1"):
        w.write(1, 0, 0, b"")
    with pytest.raises(ValueError, match="schema id 3"):
        w.add_channel("/a", "cdr", 3)
    w.abort()
    with pytest.raises(FileExistsError):
        McapWriter(p)  # never overwrites

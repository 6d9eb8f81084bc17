"""bagrecover.recover: a bag whose recorder was killed (its open segment never closed) read back with the
complete chunks of that segment; nothing to do on a closed bag; a clear error for a non-bag."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from biped_bringup.bagio import OPEN_DIR, BagError, SegmentedBagWriter, bag_info, read_bag
from biped_bringup.bagrecover import recover


def _clock(ns: int) -> bytes:
    """CDR of a rosgraph_msgs/Clock at `ns`."""
    return b"\x00\x01\x00\x00" + struct.pack("<iI", ns // 1_000_000_000, ns % 1_000_000_000)


def _killed_bag(path: Path, ticks: int) -> None:
    """A bag of /clock at 1 kHz with 1 s segments, the writer then dropped as a SIGKILL leaves it: the
    segment open, its last (unwritten) chunk lost; small chunks so the open segment holds several."""
    w = SegmentedBagWriter(path, segment_seconds=1.0, chunk_size=2048).open()
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(ticks):
        ns = k * 1_000_000
        w.write("/clock", ns, _clock(ns), publish_ns=10**18 + ns)
    seg = w._seg
    assert seg is not None and seg.mcap.message_count > 0
    seg.mcap._f.close()  # no summary, no footer; the chunk in memory is lost


def test_recover_closes_the_open_segment_with_its_complete_chunks(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    _killed_bag(bag, 2500)  # segments 0 and 1 closed (0-1 s, 1-2 s), 2 open (2.0-2.5 s)
    before = bag_info(bag)
    assert before.counts["/clock"] == 2000 and before.unclosed == ("bag_2.mcap",)
    done = recover(bag)
    assert [r.name for r in done] == ["bag_2.mcap"] and done[0].truncated is False
    n = done[0].messages
    assert 300 < n < 500  # the complete chunks (2 KB of ~30-byte records each), not the one in memory
    after = bag_info(bag)
    assert after.unclosed == () and after.files == ("bag_0.mcap", "bag_1.mcap", "bag_2.mcap")
    assert after.counts["/clock"] == 2000 + n
    msgs = read_bag(bag, raw=True)["/clock"]  # no warning: every segment is closed now
    assert [round(t * 1000) for t, _ in msgs] == list(range(2000 + n))
    assert recover(bag) == []  # nothing open any more


def test_a_file_cut_inside_a_chunk_keeps_the_chunks_before(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    _killed_bag(bag, 2500)
    f = bag / OPEN_DIR / "bag_2.mcap"
    f.write_bytes(f.read_bytes()[:-700])  # the disk lost the end of the last chunk written
    done = recover(bag)
    assert done[0].truncated is True and 0 < done[0].messages < 500
    assert bag_info(bag).counts["/clock"] == 2000 + done[0].messages


def test_not_a_bag_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="not a bag folder"):
        recover(tmp_path / "nothing")

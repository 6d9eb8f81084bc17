"""biped_core.validate: every check is total (never raises) and returns finite data within its bound or a
Refusal with a known cause (property-based, hypothesis), plus the exact cause of typical bad inputs."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from biped_core.validate import (
    CAUSES,
    MAX_TICK,
    Refusal,
    bools,
    cdr_stamp,
    names_in_order,
    quaternion,
    scalar,
    stamp_tick,
    text,
    tick,
    vector,
)
from hypothesis import given
from hypothesis import strategies as st

ODD_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                       st.sampled_from([0.0, -0.0, 1e300, -1e300, 5e-324, math.nan, math.inf, -math.inf]))
ANY_VALUE = st.one_of(ODD_FLOATS, st.integers(min_value=-(2**70), max_value=2**70), st.text(max_size=5),
                      st.none(), st.booleans())
LISTS = st.lists(ODD_FLOATS, max_size=1100) | st.lists(ANY_VALUE, max_size=12)


def _cause_known(r: object) -> bool:
    return isinstance(r, Refusal) and r.cause in CAUSES and len(r.detail) < 400


@given(LISTS, st.integers(min_value=0, max_value=12), st.floats(min_value=0.0, max_value=1e6))
def test_vector_is_total(values, n, bound) -> None:
    r = vector(values, n, bound, "x")
    if isinstance(r, Refusal):
        assert _cause_known(r)
    else:
        assert r.shape == (n,) and r.dtype == np.float64
        assert np.all(np.isfinite(r)) and np.all(np.abs(r) <= bound)


@given(ANY_VALUE, st.floats(min_value=0.0, max_value=1e6))
def test_scalar_is_total(value, bound) -> None:
    r = scalar(value, bound, "x", lo=0.0)
    if isinstance(r, Refusal):
        assert _cause_known(r)
    else:
        assert math.isfinite(r) and 0.0 <= r <= bound


@given(LISTS, st.floats(min_value=1e-6, max_value=0.5))
def test_quaternion_is_total(values, tol) -> None:
    r = quaternion(values, tol, "q")
    if isinstance(r, Refusal):
        assert _cause_known(r)
    else:
        assert r.shape == (4,) and abs(np.linalg.norm(r) - 1.0) <= tol


@given(st.lists(st.one_of(st.text(max_size=8), st.sampled_from(["a", "b", "c"])), max_size=6))
def test_names_in_order_is_total(names) -> None:
    r = names_in_order(names, ["a", "b", "c"], "name")
    assert (r is None) == (names == ["a", "b", "c"])
    assert r is None or r.cause == "names"


@given(ANY_VALUE, st.integers(min_value=-1, max_value=MAX_TICK), st.integers(min_value=1, max_value=10**6))
def test_tick_is_total(value, latest, lead) -> None:
    r = tick(value, "tick", latest, lead)
    if isinstance(r, Refusal):
        assert _cause_known(r)
    else:
        assert 0 <= r <= MAX_TICK and (latest < 0 or r <= latest + lead)


@given(ANY_VALUE, ANY_VALUE)
def test_stamp_tick_is_total(sec, nanosec) -> None:
    r = stamp_tick(sec, nanosec, "stamp", 5, 1000)
    assert _cause_known(r) or 0 <= r <= 1005


@given(st.binary(max_size=40))
def test_cdr_stamp_is_total(data) -> None:
    r = cdr_stamp(data, "h")
    if isinstance(r, Refusal):
        assert r.cause == "cdr"
    else:
        sec, nsec = r
        assert -(2**31) <= sec < 2**31 and 0 <= nsec < 2**32


@given(st.one_of(st.text(max_size=200), ANY_VALUE))
def test_text_is_total(value) -> None:
    r = text(value, 64, "gait", ("walk", "run"))
    assert _cause_known(r) or r in ("walk", "run")


@given(st.lists(ANY_VALUE, max_size=5))
def test_bools_is_total(values) -> None:
    r = bools(values, 2, "c")
    assert _cause_known(r) or (r.shape == (2,) and r.dtype == bool)


@pytest.mark.parametrize(("values", "cause"), [
    ([1.0] * 9, "length"), ([], "length"), ([1.0] * 1000, "length"), ([math.nan, 0, 0], "non_finite"),
    ([math.inf, 0, 0], "non_finite"), ([1e300, 0, 0], "magnitude"), (["a", 0, 0], "value"),
])
def test_vector_causes(values, cause) -> None:
    r = vector(values, 3, 100.0, "x")
    assert isinstance(r, Refusal) and r.cause == cause


def test_valid_data_pass_unchanged() -> None:
    v = vector([0.1, -0.0, 2.5], 3, 10.0, "x")
    assert isinstance(v, np.ndarray) and v.tolist() == [0.1, -0.0, 2.5]
    assert quaternion([1.0, 0.0, 0.0, 0.0], 1e-3, "q").tolist() == [1.0, 0.0, 0.0, 0.0]
    assert quaternion([-0.0, -0.0, -0.0, -0.0], 0.01, "q").cause == "magnitude"  # a zero quaternion
    assert stamp_tick(2, 5_000_000, "s") == 2005
    assert stamp_tick(-1, 0, "s").cause == "stamp_range"
    assert stamp_tick(0, 10**9, "s").cause == "stamp_range"
    assert stamp_tick(2**31 - 1, 0, "s").cause == "stamp_range"
    assert tick(5000, "t", latest=10, max_lead=1000).cause == "tick_range"
    assert tick(5, "t", latest=10, max_lead=1000) == 5  # stale: the gates drop it
    assert names_in_order(["b", "a", "c"], ["a", "b", "c"], "n").detail.endswith("order")
    assert names_in_order(["a", "a", "c"], ["a", "b", "c"], "n").detail.endswith("duplicated names")
    le = b"\x00\x01\x00\x00" + struct.pack("<iI", 3, 7)
    be = b"\x00\x00\x00\x00" + struct.pack(">iI", 3, 7)
    assert cdr_stamp(le, "h") == (3, 7) and cdr_stamp(be, "h") == (3, 7)
    assert cdr_stamp(le[:11], "h").cause == "cdr"
    assert cdr_stamp(b"\x07" + le[1:], "h").cause == "cdr"
    with pytest.raises(ValueError):
        Refusal("nonsense", "")

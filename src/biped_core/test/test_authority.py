"""biped_core.authority: the per-run MAC of the controlled messages."""

from __future__ import annotations

import pytest
from biped_core.authority import KEY_ENV, Authority, new_key
from biped_core.validate import Refusal


def test_signed_message_passes_and_any_change_is_refused() -> None:
    a = Authority(new_key())
    mac = a.mac("/joint_command", 120, b"efforts")
    assert len(mac) == 32 and a.check(mac, "/joint_command", 120, b"efforts") is None
    for topic, tick, content in (("/joint_command", 121, b"efforts"), ("/joint_command", 120, b"effortz"),
                                 ("/foot_wrenches", 120, b"efforts")):
        r = a.check(mac, topic, tick, content)
        assert isinstance(r, Refusal) and r.cause == "forged", (topic, tick, content)
    r = a.check("", "/joint_command", 120, b"efforts")
    assert isinstance(r, Refusal) and r.cause == "unsigned"


def test_another_runs_key_does_not_verify() -> None:
    mine, other = Authority(new_key()), Authority(new_key())
    r = mine.check(other.mac("/state_estimate", 5, b"x"), "/state_estimate", 5, b"x")
    assert isinstance(r, Refusal) and r.cause == "forged"


def test_without_a_key_signing_and_checking_are_off() -> None:
    a = Authority.from_env({})
    assert not a.enabled and a.mac("/joint_command", 1, b"") == ""
    assert a.check("", "/joint_command", 1, b"") is None
    assert Authority.from_env({KEY_ENV: new_key()}).enabled


def test_a_malformed_key_is_refused() -> None:
    with pytest.raises(ValueError, match=KEY_ENV):
        Authority("abcd")

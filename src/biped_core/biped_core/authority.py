"""Who may command the robot: a per-run key and a message authentication code (MAC) per message. No ROS.

rclpy's message info carries no publisher GID (Jazzy: timestamps and sequence numbers only), so a
subscriber cannot tell which publisher sent a message; DDS security (SROS2) is not in the PyPI wheels. So
``biped run`` makes a random key for each run and hands it to its own nodes in the environment
(``BIPED_RUN_KEY``, 32 hex digits: not on disk, not a ROS parameter, not on the network). A node that
publishes a controlled topic signs each message: ``auth`` = keyed BLAKE2b (16 bytes, hex) of the topic,
the tick and the message's content; the node that takes it recomputes the MAC and refuses a message whose
MAC is missing ("unsigned": a foreign publisher) or wrong ("forged"). A publisher on the network that reads
the graph's messages sees MACs but not the key: it can replay a message of a tick already answered (the
lockstep gates drop copies of an answered tick), not make a new one or alter one.

Without ``BIPED_RUN_KEY`` (nodes started by hand, tests with their own publishers) signing and checking are
off: ``Authority.enabled`` is False and ``check`` accepts everything.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from collections.abc import Mapping

from biped_core.validate import Refusal

KEY_ENV = "BIPED_RUN_KEY"
KEY_BYTES = 16
MAC_BYTES = 16


def new_key() -> str:
    """A fresh run key: 32 hex digits."""
    return secrets.token_hex(KEY_BYTES)


class Authority:
    """Signs and checks the ``auth`` field of the graph's controlled messages (module docstring)."""

    def __init__(self, key_hex: str | None) -> None:
        """key_hex: the run key (32 hex digits) or None / "" (disabled). Raises ValueError on a bad key."""
        self.key = bytes.fromhex(key_hex) if key_hex else b""
        if key_hex and len(self.key) != KEY_BYTES:
            raise ValueError(f"{KEY_ENV}: expected {2 * KEY_BYTES} hex digits, got {len(key_hex)}")

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Authority:
        env = os.environ if environ is None else environ
        return cls(env.get(KEY_ENV) or None)

    @property
    def enabled(self) -> bool:
        return bool(self.key)

    @property
    def mac_length(self) -> int:
        """Characters of every MAC :meth:`mac` returns (hex digits; 0 when disabled: "")."""
        return 2 * MAC_BYTES if self.key else 0

    def mac(self, topic: str, tick: int, content: bytes) -> str:
        """The MAC (32 hex digits) of a message of ``topic`` for sim tick ``tick`` with ``content`` (the
        message's payload bytes, e.g. its CDR with ``auth`` empty); "" when disabled."""
        if not self.key:
            return ""
        h = hashlib.blake2b(key=self.key, digest_size=MAC_BYTES, person=b"biped-run-auth")
        h.update(topic.encode())
        h.update(b"\0")
        h.update(int(tick).to_bytes(8, "little", signed=True))
        h.update(content)
        return h.hexdigest()

    def check(self, auth: str, topic: str, tick: int, content: bytes) -> Refusal | None:
        """None if ``auth`` is the MAC of this message (or checking is off), else the Refusal: cause
        "unsigned" (no MAC: a publisher outside the run) or "forged" (a wrong MAC)."""
        if not self.key:
            return None
        if not auth:
            return Refusal("unsigned", f"tick {tick}: no run MAC (a publisher outside this run)")
        if not hmac.compare_digest(auth, self.mac(topic, tick, content)):
            return Refusal("forged", f"tick {tick}: the run MAC does not match the message")
        return None

"""A minimal Foxglove WebSocket client (``websockets`` + ``protobuf``), independent of foxglove-sdk: what the
live view's system test and scripts/foxglove_snapshot.py use to see what a Foxglove app sees. No rclpy.

Protocol (foxglove.sdk.v1 / foxglove.websocket.v1): the server sends text frames ``{"op": "serverInfo"}``
and ``{"op": "advertise", "channels": [{"id", "topic", "encoding", "schemaName", "schema",
"schemaEncoding"}]}``; the client sends ``{"op": "subscribe", "subscriptions": [{"id", "channelId"}]}``; data
arrives as binary frames: byte 0x01, uint32 subscription id, uint64 log time (ns), payload (little endian).
Payloads decode with the advertised schema: protobuf (a base64 FileDescriptorSet) or ros2msg/CDR (rosbags).
"""

from __future__ import annotations

import base64
import json
import struct
import time
from dataclasses import dataclass
from typing import Any

MESSAGE_DATA = 0x01
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")


@dataclass(frozen=True)
class Message:
    """One message received: topic, log time (ns), payload bytes."""

    topic: str
    log_time: int
    data: bytes


class FoxgloveClient:
    """Connects to ``url`` (retrying until ``timeout`` s wall), tracks advertised channels, subscribes,
    receives and decodes."""

    def __init__(self, url: str, timeout: float = 30.0) -> None:
        from websockets.sync.client import connect

        deadline = time.monotonic() + timeout
        while True:
            try:
                self._conn = connect(url, subprotocols=list(SUBPROTOCOLS), open_timeout=5.0,  # type: ignore[arg-type]
                                     max_size=None)
                self.ws = self._conn.__enter__()  # websockets wants its connection entered as a context
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.closed = False
        self.server_info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}  # topic -> advertised channel
        self._subs: dict[int, str] = {}  # subscription id -> topic
        self._classes: dict[str, Any] = {}
        self._typestore: Any = None

    def close(self) -> None:
        self._conn.__exit__(None, None, None)

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _handle_text(self, text: str) -> None:
        msg = json.loads(text)
        if msg.get("op") == "serverInfo":
            self.server_info = msg
        elif msg.get("op") == "advertise":
            for ch in msg["channels"]:
                self.channels[ch["topic"]] = ch
        elif msg.get("op") == "unadvertise":
            ids = set(msg.get("channelIds", []))
            self.channels = {t: c for t, c in self.channels.items() if c["id"] not in ids}

    def receive(self, timeout: float) -> Message | None:
        """The next data message within ``timeout`` s (text frames are handled on the way), or None (also
        once the server has closed the connection: ``closed``)."""
        from websockets.exceptions import ConnectionClosed

        if self.closed:
            return None
        end = time.monotonic() + timeout
        while (left := end - time.monotonic()) > 0:
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return None
            except ConnectionClosed:  # the server stopped (e.g. at the end of a run)
                self.closed = True
                return None
            if isinstance(frame, str):
                self._handle_text(frame)
                continue
            if frame[0] == MESSAGE_DATA:
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = self._subs.get(sub)
                if topic is not None:
                    return Message(topic, log_time, bytes(frame[13:]))
        return None

    def wait_advertised(self, topics: list[str], timeout: float) -> bool:
        """Receive until every topic is advertised (True) or ``timeout`` s pass (False)."""
        end = time.monotonic() + timeout
        while not set(topics) <= set(self.channels) and time.monotonic() < end:
            self.receive(min(0.2, max(end - time.monotonic(), 0.01)))
        return set(topics) <= set(self.channels)

    def subscribe(self, topics: list[str]) -> None:
        subs = []
        for topic in topics:
            sid = len(self._subs) + 1
            self._subs[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def decode(self, msg: Message) -> Any:
        """The payload decoded with its channel's schema: a protobuf message, or a rosbags message (CDR)."""
        ch = self.channels[msg.topic]
        if ch.get("schemaEncoding") == "protobuf" or ch["encoding"] == "protobuf":
            return self._protobuf_class(ch)().FromString(msg.data)
        if ch["encoding"] == "cdr":
            if self._typestore is None:
                from biped_bringup.bagio import make_typestore

                self._typestore = make_typestore()
            return self._typestore.deserialize_cdr(msg.data, ch["schemaName"])
        raise ValueError(f"{msg.topic}: encoding {ch['encoding']!r} not decoded here")

    def _protobuf_class(self, ch: dict[str, Any]) -> Any:
        name = ch["schemaName"]
        if name not in self._classes:
            from google.protobuf import (  # type: ignore[import-untyped]
                descriptor_pb2,
                descriptor_pool,
                message_factory,
            )

            fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(ch["schema"]))
            pool = descriptor_pool.DescriptorPool()
            for f in fds.file:
                pool.Add(f)
            self._classes[name] = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
        return self._classes[name]

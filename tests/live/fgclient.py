"""A test client of the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``).

Speaks the protocol from its public description (JSON control messages, binary ``MessageData``
frames: opcode 0x01, uint32 subscription id, uint64 log time, payload) over the ``websockets``
package, and decodes the ``cdr`` payloads from the *advertised* ``ros2msg`` schema text with
``mcap-ros2-support``'s decoder -- code nobody here wrote, so the bridge's channels are checked
against an independent reader, not against the twin's own.
"""

from __future__ import annotations

import json
import socket
import struct
import time
from typing import Any

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class FoxgloveClient:
    def __init__(self, url: str, timeout_s: float = 10.0):
        self._cm = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout_s, max_size=None)
        self.ws = self._cm.__enter__()
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[int, dict[str, Any]] = {}
        self.by_topic: dict[str, dict[str, Any]] = {}
        self._sub_topic: dict[int, str] = {}
        self._next_sub = 1
        #: (topic, log_time_ns, payload, receive time.monotonic()) in arrival order
        self.messages: list[tuple[str, int, bytes, float]] = []
        self._decoders = DecoderFactory()

    def close(self) -> None:
        self._cm.__exit__(None, None, None)

    def __enter__(self) -> "FoxgloveClient":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def pump(self, timeout_s: float) -> bool:
        """Take in one frame (False when none came within ``timeout_s``)."""
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return False
        if isinstance(frame, str):
            m = json.loads(frame)
            if m["op"] == "serverInfo":
                self.server_info = m
            elif m["op"] == "advertise":
                for ch in m["channels"]:
                    self.channels[ch["id"]] = ch
                    self.by_topic[ch["topic"]] = ch
            elif m["op"] == "unadvertise":
                for cid in m["channelIds"]:
                    ch = self.channels.pop(cid, None)
                    if ch is not None:
                        self.by_topic.pop(ch["topic"], None)
            return True
        assert frame[0] == 0x01, f"unexpected binary opcode {frame[0]}"
        sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
        self.messages.append((self._sub_topic[sub_id], log_time, bytes(frame[13:]), time.monotonic()))
        return True

    def wait_channels(self, topics: list[str], timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while not all(t in self.by_topic for t in topics):
            if time.monotonic() > end:
                raise AssertionError(f"not advertised within {timeout_s} s: {set(topics) - set(self.by_topic)}; "
                                     f"have {sorted(self.by_topic)}")
            self.pump(0.1)

    def subscribe(self, topics: list[str]) -> None:
        subs = []
        for t in topics:
            sid = self._next_sub
            self._next_sub += 1
            self._sub_topic[sid] = t
            subs.append({"id": sid, "channelId": self.by_topic[t]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def received(self, topic: str) -> list[tuple[int, bytes, float]]:
        return [(lt, p, rt) for t, lt, p, rt in self.messages if t == topic]

    def wait_until(self, predicate, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > end:
                raise AssertionError(f"condition not met within {timeout_s} s; got "
                                     f"{[(t, len(p)) for t, _, p, _ in self.messages][-10:]}")
            self.pump(0.1)

    def decode(self, topic: str, payload: bytes) -> Any:
        """The message decoded by mcap_ros2 from the channel's advertised schema."""
        ch = self.by_topic[topic]
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", ch
        schema = Schema(id=ch["id"], name=ch["schemaName"], encoding="ros2msg", data=ch["schema"].encode())
        return self._decoders.decoder_for("cdr", schema)(payload)

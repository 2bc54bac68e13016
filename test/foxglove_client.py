"""A Foxglove WebSocket client of the tests' own (the `websockets` package, subprotocol foxglove.sdk.v1): what the
Foxglove app does to show a channel, read back by the protocol's spec, not by the SDK under test."""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field

from websockets.sync.client import ClientConnection, connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 0x01, 0x02  # opcodes of the server's binary messages


@dataclass
class FoxgloveClient:
    """Connected to a server: the channels it has advertised (by topic), what it sent on each subscription."""

    ws: ClientConnection
    channels: dict[str, dict] = field(default_factory=dict)
    subscriptions: dict[str, int] = field(default_factory=dict)  # topic -> subscription id
    messages: dict[int, list[tuple[int, bytes]]] = field(default_factory=dict)  # id -> [(log time ns, payload)]
    times: list[int] = field(default_factory=list)
    server_info: dict | None = None

    @classmethod
    def connect(cls, url: str) -> FoxgloveClient:
        """Connect to a server that listens; use as `with ... as client:`."""
        return cls(connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=10).__enter__())

    def pump(self, timeout_s: float = 0.2) -> None:
        """Take what the server sent within `timeout_s`."""
        end = time.monotonic() + timeout_s
        while (left := end - time.monotonic()) > 0:
            try:
                data = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            if isinstance(data, str):
                op = json.loads(data)
                if op["op"] == "serverInfo":
                    self.server_info = op
                elif op["op"] == "advertise":
                    self.channels.update({ch["topic"]: ch for ch in op["channels"]})
                elif op["op"] == "unadvertise":
                    gone = set(op["channelIds"])
                    self.channels = {t: ch for t, ch in self.channels.items() if ch["id"] not in gone}
            elif data[0] == MESSAGE_DATA:
                sub, log_time = struct.unpack_from("<IQ", data, 1)
                self.messages.setdefault(sub, []).append((log_time, bytes(data[13:])))
            elif data[0] == TIME:
                self.times.append(struct.unpack_from("<Q", data, 1)[0])

    def until(self, condition, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f"not within {timeout_s} s; advertised: {sorted(self.channels)}")
            self.pump()

    def subscribe(self, topic: str) -> int:
        sub = len(self.subscriptions) + 1
        self.subscriptions[topic] = sub
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub, "channelId":
                                                                       self.channels[topic]["id"]}]}))
        return sub

    def unsubscribe(self, topic: str) -> None:
        self.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [self.subscriptions.pop(topic)]}))

    def received(self, topic: str) -> list[tuple[int, bytes]]:
        return self.messages.get(self.subscriptions.get(topic, -1), [])

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.ws.__exit__(*exc)

"""A minimal client of a live run's Foxglove WebSocket server (arborist.recording.live), for tests
and benchmarks of live plots: it subscribes to one topic and keeps every message it receives,
decoded, with its arrival time.

    client = LiveClient(server.url, "/arm/joint_state")
    client.start()
    assert client.subscribed.wait(10), client.error
    ...
    client.stop.set(); client.join(5)
    client.received            # [(monotonic s, {field: value}), ...]

It needs the `websockets` package (arborist's [dev] extra).
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from typing import Any

from arborist.recording import joint_state

SUBPROTOCOL = "foxglove.sdk.v1"
"""What foxglove-sdk >= 0.30 speaks (the ws-protocol's successor)."""


class LiveClient(threading.Thread):
    """Subscribes to one topic and keeps the arrival time (monotonic s) and payload of every
    message on it; `error` holds what ended it early (None while it works)."""

    def __init__(self, url: str, topic: str):
        super().__init__(daemon=True)
        self.url, self.topic = url, topic
        self.received: list[tuple[float, dict[str, Any]]] = []
        self.encoding = ""
        self.subscribed = threading.Event()
        self.stop = threading.Event()
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            import websockets
        except ImportError as error:
            self.error = error
            return
        try:
            asyncio.run(self._listen(websockets))
        except websockets.ConnectionClosedOK:
            pass  # the run ended: its recorder stopped the server
        except BaseException as error:  # reported by whoever reads `error`
            self.error = error

    async def _listen(self, websockets: Any) -> None:
        async with websockets.connect(self.url, subprotocols=[SUBPROTOCOL]) as ws:
            while not self.stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    await self._control(ws, json.loads(frame))
                elif frame[0] == 0x01:  # message data: op, subscription u32, log time u64, data
                    (subscription,) = struct.unpack_from("<I", frame, 1)
                    if subscription == 1:
                        self.received.append((time.monotonic(), self._decode(frame[13:])))

    async def _control(self, ws: Any, message: dict[str, Any]) -> None:
        if message.get("op") != "advertise" or self.subscribed.is_set():
            return
        for channel in message["channels"]:
            if channel["topic"] == self.topic:
                self.encoding = channel["encoding"]
                subscribe = {"id": 1, "channelId": channel["id"]}
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscribe]}))
                self.subscribed.set()

    def _decode(self, data: bytes) -> dict[str, Any]:
        if self.encoding == "cdr":  # arborist's joint states: one fixed CDR layout
            (state,) = joint_state.decode([data])
            return {name: state[name] for name in joint_state.DTYPE.names}
        return json.loads(data)

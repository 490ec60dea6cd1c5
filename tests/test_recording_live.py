"""Live plots: a plain WebSocket client of the Foxglove protocol receives a live run's channels."""

from __future__ import annotations

import asyncio
import json
import statistics
import struct
import threading
import time
from pathlib import Path

import pytest

from arborist.mission import MissionRun, default_registry, validate_mission
from arborist.recording import joint_state

websockets = pytest.importorskip("websockets")  # a dev dependency (pyproject [dev])

SORT = Path(__file__).resolve().parents[1] / "missions" / "sort.yaml"
SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk >= 0.30 speaks (ws-protocol's successor)


class Client(threading.Thread):
    """Subscribes to one topic and keeps the wall time and payload of every message on it."""

    def __init__(self, url: str, topic: str):
        super().__init__(daemon=True)
        self.url, self.topic = url, topic
        self.received: list[tuple[float, dict]] = []
        self.encoding = ""
        self.subscribed = threading.Event()
        self.stop = threading.Event()
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            asyncio.run(self._listen())
        except websockets.ConnectionClosedOK:
            pass  # the run ended: its recorder stopped the server
        except BaseException as error:  # reported by the test
            self.error = error

    async def _listen(self) -> None:
        async with websockets.connect(self.url, subprotocols=[SUBPROTOCOL]) as ws:
            while not self.stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message.get("op") == "advertise":
                        for channel in message["channels"]:
                            if channel["topic"] == self.topic:
                                self.encoding = channel["encoding"]
                                subscribe = {"id": 1, "channelId": channel["id"]}
                                await ws.send(
                                    json.dumps({"op": "subscribe", "subscriptions": [subscribe]})
                                )
                                self.subscribed.set()
                elif frame[0] == 0x01:  # message data: op, subscription u32, log time u64, data
                    (subscription,) = struct.unpack_from("<I", frame, 1)
                    assert subscription == 1
                    self.received.append((time.monotonic(), self._decode(frame[13:])))

    def _decode(self, data: bytes) -> dict:
        if self.encoding == "cdr":  # arborist's joint states: one fixed CDR layout
            (state,) = joint_state.decode([data])
            return {name: state[name] for name in joint_state.DTYPE.names}
        return json.loads(data)


def _loop_rate(mission, seconds: float, observers: list, tmp: Path, started=None) -> float:
    """Ticks per wall second of a real-time sim run over `seconds` (`started()` is called
    once the run started: its recording's channels exist)."""
    with MissionRun(
        mission,
        device="sim",
        realtime=True,
        record=True,
        report_path=tmp / "live.json",
        observers=observers,
    ) as run:
        run.start()
        if started is not None:
            started()
        start = time.monotonic()
        ticks = 0
        while time.monotonic() - start < seconds:
            run.tick()
            ticks += 1
            run.robot.sleep(run.period_s)
        rate = ticks / (time.monotonic() - start)
        run.finish("interrupted", "the test's time is up")
    return rate


def test_a_live_run_streams_joint_states_without_slowing_the_loop(tmp_path):
    from arborist.recording.live import LiveServer

    mission, issues = validate_mission(SORT, default_registry())
    assert not issues
    with_server, without = [], []
    rates = []
    for round_ in range(5):
        for side in ("on", "off") if round_ % 2 == 0 else ("off", "on"):
            if side == "off":
                without.append(_loop_rate(mission, 1.2, [], tmp_path))
                continue
            server = LiveServer(port=0)
            client = Client(server.url, "/arm/joint_state")
            client.start()

            def subscribed(client: Client = client) -> None:
                assert client.subscribed.wait(10), client.error

            try:
                rate = _loop_rate(mission, 1.2, [server], tmp_path, subscribed)
            finally:
                time.sleep(0.2)
                client.stop.set()
                client.join(5)
                server.close()
            assert client.error is None, client.error
            times = [t for t, _ in client.received]
            assert len(times) > 10
            rates.append(len(times) / (times[-1] - times[0]))
            with_server.append(rate)
            sample = client.received[-1][1]
            assert len(sample["q_rad"]) == 3 and "torque_nm" in sample
    assert statistics.median(rates) >= 50.0, rates  # joint states reach the client at >= 50 Hz
    loss = 1 - statistics.median(with_server) / statistics.median(without)
    assert loss <= 0.05, (with_server, without)

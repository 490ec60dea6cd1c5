"""Live plots: a plain WebSocket client of the Foxglove protocol receives a live run's channels."""

from __future__ import annotations

from pathlib import Path

import pytest

from arborist.mission import MissionRun, default_registry, validate_mission
from arborist.testing.live_client import LiveClient

pytest.importorskip("websockets")  # a dev dependency (pyproject [dev])

SORT = Path(__file__).resolve().parents[1] / "missions" / "sort.yaml"
TICKS = 100


def test_every_joint_state_logged_while_subscribed_reaches_the_live_client(tmp_path):
    """The client gets the recording's own joint states, in order, none lost or changed: the
    messages it received are a contiguous run of those in the MCAP file (it subscribed after
    the first, and the server stops with the run). How much the loop slows is measured by
    bench/bench_live_plot.py, not here."""
    from arborist.recording.live import LiveServer
    from arborist.recording.reader import load_run

    mission, issues = validate_mission(SORT, default_registry())
    assert not issues
    server = LiveServer(port=0)
    client = LiveClient(server.url, "/arm/joint_state")
    client.start()

    try:
        with MissionRun(
            mission,
            device="sim",
            realtime=True,
            record=True,
            report_path=tmp_path / "live.json",
            observers=[server],
        ) as run:
            run.start()  # the recording's channels exist from here
            assert client.subscribed.wait(10), client.error
            for _ in range(TICKS):
                run.tick()
                run.robot.sleep(run.period_s)
            run.finish("interrupted", "the test's ticks are done")
    finally:
        client.stop.set()
        client.join(5)
        server.close()
    assert client.error is None, client.error
    assert client.encoding == "cdr"
    received = [sample for _, sample in client.received]
    assert len(received) > 10
    recorded = load_run(tmp_path / "live.json").telemetry
    times = list(recorded.time_s)
    first = times.index(float(received[0]["t_s"]))
    assert [float(m["t_s"]) for m in received] == times[first : first + len(received)]
    for k, sample in enumerate(received):
        assert list(sample["q_rad"]) == list(recorded.q_rad[first + k])

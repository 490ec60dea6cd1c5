"""What a live-plot client costs the control loop: real-time sort runs with and without one.

    python bench/bench_live_plot.py [--rounds N] [--seconds S] [--short]

The sort mission runs on the simulator in real time (100 Hz ticks, recorded as `arborist run`
records), for `seconds` of wall time per side: without a live server (off), with a LiveServer
and a WebSocket client subscribed to /arm/joint_state (on), and without again (an A/A control:
the noise floor), in rotating order, `rounds` times. Printed: the median loop rate of each side
(Hz), the median of the paired losses on / off with quartiles (target <= 5 %), the control's,
and how many joint states reached the client per second of robot time.

--short: 1 round of 0.5 s each, for the suite's smoke run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _interleave import quartiles, rotated

from arborist.mission import MissionRun, default_registry, validate_mission

ROOT = Path(__file__).resolve().parents[1]
TARGET_LOSS_PERCENT = 5.0


def loop_rate(mission, seconds: float, folder: Path, live: bool) -> tuple[float, float]:
    """Ticks per wall second of a real-time run over `seconds`, and the joint states per second
    of robot time that reached a subscribed client (0 without one)."""
    from arborist.recording.live import LiveServer
    from arborist.testing.live_client import LiveClient

    server = LiveServer(port=0) if live else None
    client = LiveClient(server.url, "/arm/joint_state") if server is not None else None
    try:
        with MissionRun(
            mission,
            device="sim",
            realtime=True,
            record=True,
            report_path=folder / "live.json",
            observers=[server] if server is not None else [],
        ) as run:
            run.start()
            if client is not None:
                client.start()
                if not client.subscribed.wait(10):
                    sys.exit(f"the live client did not subscribe: {client.error}")
            start, ticks = time.monotonic(), 0
            while time.monotonic() - start < seconds:
                run.tick()
                ticks += 1
                run.robot.sleep(run.period_s)
            rate = ticks / (time.monotonic() - start)
            run.finish("interrupted", "the benchmark's time is up")
    finally:
        if client is not None:
            client.stop.set()
            client.join(5)
        if server is not None:
            server.close()
    if client is None:
        return rate, 0.0
    if client.error is not None:
        sys.exit(f"the live client failed: {client.error}")
    stamps = [float(sample["t_s"]) for _, sample in client.received]  # robot time, s
    span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
    return rate, (len(stamps) - 1) / span if span > 0 else 0.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=9, help="rounds of off, on, control")
    parser.add_argument("--seconds", type=float, default=1.5, help="wall time per side (s)")
    parser.add_argument("--short", action="store_true", help="1 round of 0.5 s (smoke run)")
    args = parser.parse_args(argv)
    if args.short:
        args.rounds, args.seconds = 1, 0.5
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    if not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    try:
        import websockets  # noqa: F401
    except ImportError:
        sys.exit("bench_live_plot needs the websockets package (pip install -e '.[dev]')")
    mission, issues = validate_mission(ROOT / "missions/sort.yaml", default_registry())
    if issues:
        sys.exit("\n".join(str(issue) for issue in issues))
    rates: dict[str, list[float]] = {"off": [], "on": [], "ctl": []}
    received: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        loop_rate(mission, 0.3, folder, live=True)  # warm up: imports, the server's threads
        for k in range(args.rounds):
            order = rotated(k)
            for side in order:
                rate, got = loop_rate(mission, args.seconds, folder, live=side == "on")
                rates[side].append(rate)
                if side == "on":
                    received.append(got)
    losses = [100 * (a - b) / a for a, b in zip(rates["off"], rates["on"], strict=True)]
    noise = [100 * (a - b) / a for a, b in zip(rates["off"], rates["ctl"], strict=True)]
    loss, (q1, q3) = statistics.median(losses), quartiles(losses)
    ok = "OK" if loss <= TARGET_LOSS_PERCENT else "MISSED"
    print(f"live plot: real-time sort runs, {args.rounds} rounds of {args.seconds:g} s a side")
    print(f"  loop rate, no live client: {statistics.median(rates['off']):.1f} Hz (median)")
    print(f"  loop rate, a live client:  {statistics.median(rates['on']):.1f} Hz")
    print(
        f"  loss: {loss:.1f} % median of paired rounds, quartiles {q1:.1f} .. {q3:.1f} %"
        f"   (target <= {TARGET_LOSS_PERCENT:g} %)  {ok}"
    )
    n1, n3 = quartiles(noise)
    print(f"  A/A control: {statistics.median(noise):.1f} %, quartiles {n1:.1f} .. {n3:.1f} %")
    print(
        f"  joint states at the client: {statistics.median(received):.1f} per second of robot "
        "time (median; one per state exchange)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

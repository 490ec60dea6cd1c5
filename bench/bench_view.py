"""Benchmark of the live view: scene updates per second, and the control loop with the view on/off.

    python bench/bench_view.py [--seconds 3] [--rounds 7] [--rate 60] [--device mock|sim]
                               [--no-browser]

1. Scene updates/s sustained: a real meshcat server (and, when chromium is installed, a headless
   browser connected to it, so every command also goes out over the websocket); each update moves
   the arm and recolours one tree node. Target >= 60 updates/s.
2. Control-loop rate: a mission-shaped loop (tick a 20-node py_trees tree, read the robot status,
   send a setpoint, step 1 ms of robot time, build the tick snapshot) on the device, as fast as it
   goes, with a no-op tick observer (view off) and the LiveView (view on, 60 Hz cap). Target:
   <= 5 % loss of loop rate. Also printed: the view's frames/s meanwhile.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import py_trees

from arborist.robot import RobotDescription
from arborist.view import LiveView, TreeLayout
from arborist.view.backend import MeshcatSink
from arborist.view.scene import Scene


def open_browser(url: str) -> subprocess.Popen | None:
    """A headless chromium showing the scene, or None when chromium is not installed."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        return None
    profile = tempfile.mkdtemp(prefix="bench-view-")
    return subprocess.Popen(
        [
            chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--user-data-dir={profile}",
            "--window-size=800,600",
            url,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def make_tree(leaves: int = 15) -> py_trees.behaviour.Behaviour:
    """A sort-shaped tree: a sequence of selectors over counting leaves (about 20 nodes)."""
    groups = []
    for g in range(leaves // 3):
        children = [
            py_trees.behaviours.TickCounter(f"step {g}.{k}", 3 + k, py_trees.common.Status.SUCCESS)
            for k in range(3)
        ]
        groups.append(py_trees.composites.Sequence(f"object {g}", memory=True, children=children))
    return py_trees.decorators.Repeat(
        "forever",
        py_trees.composites.Sequence("sort", memory=True, children=groups),
        num_success=-1,
    )


def bench_updates(description: RobotDescription, seconds: float, browser: bool) -> float:
    """Scene updates/s through a real meshcat server (arm move + one node recoloured each)."""
    sink = MeshcatSink()
    proc = open_browser(sink.url) if browser else None
    try:
        scene = Scene(sink, description)
        scene.build()
        root = make_tree()
        layout = TreeLayout.from_root(root)
        scene.set_tree(layout)
        if proc is not None:
            time.sleep(3.0)  # let the page load and connect its websocket
        statuses = ("RUNNING", "SUCCESS", "FAILURE", "INVALID")
        n = 0
        start = time.perf_counter()
        while time.perf_counter() - start < seconds:
            t = n * 0.01
            scene.update_arm([0.5 * math.sin(t), 0.6 + 0.3 * math.sin(1.3 * t), 0.2], 0.5)
            row = layout.rows[n % len(layout.rows)]
            scene.update_tree({row.id: statuses[(n // len(layout.rows)) % 4]})
            n += 1
        elapsed = time.perf_counter() - start
        print(
            f"  {n} updates, {scene.messages} meshcat commands in {elapsed:.2f} s "
            f"({'with' if proc is not None else 'without'} a browser connected)"
        )
        return n / elapsed
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait()
        sink.close()


def control_loop(robot, seconds: float, observers: list) -> float:
    """Iterations/s of a mission-shaped control loop over `seconds` of wall time."""
    from arborist.mission.run import TickSnapshot

    root = make_tree()
    root.setup_with_descendants()
    nodes = {node.id: node for node in root.iterate()}
    n = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        root.tick_once()
        status = robot.status()
        t = robot.now()
        target = np.array([0.4 * math.sin(t), 0.7 + 0.2 * math.sin(0.7 * t), 0.1])
        robot.move_joints(target)
        robot.sleep(0.001)
        if observers:
            snapshot = TickSnapshot(
                tick=n,
                time_s=t,
                root=root,
                statuses={node.id: node.status for node in root.iterate()},
                nodes=nodes,
                robot=robot,
                _robot_status=status,
            )
            for observer in observers:
                observer(snapshot)
        n += 1
    return n / (time.perf_counter() - start)


def bench_loop(
    device: str, seconds: float, rounds: int, rate_hz: float
) -> tuple[float, float, float, float]:
    """Loop rates with the view off and on, the paired loss, and the view's frames/s meanwhile.

    Both sides have a tick observer, since `arborist run` always has one (the terminal view):
    off, a no-op observer; on, the LiveView. Rounds alternate off/on and the loss is the median
    of the per-pair losses, so that both sides share the noise of other processes on the cores.
    """
    from arborist.drivers import connect

    def no_view(snapshot) -> None:
        return None

    off, on, fps = [], [], []
    view = LiveView(rate_hz=rate_hz)
    view.start()
    try:
        with connect(device) as robot:
            control_loop(robot, 0.3, [no_view])  # warm up
            control_loop(robot, 0.3, [view])
            for _ in range(rounds):
                off.append(control_loop(robot, seconds, [no_view]))
                frames = view.stats.frames
                start = time.perf_counter()
                on.append(control_loop(robot, seconds, [view]))
                fps.append((view.stats.frames - frames) / (time.perf_counter() - start))
        view.flush()
        stats = view.stats
        print(
            f"  view: {stats.published} snapshots published, {stats.frames} frames, "
            f"{stats.messages} meshcat commands, {stats.coalesced} coalesced, error={stats.error}"
        )
        print(f"  rounds, off: {[round(x) for x in off]}")
        print(f"  rounds, on:  {[round(x) for x in on]}")
    finally:
        view.close()
    loss = statistics.median(100.0 * (a - b) / a for a, b in zip(off, on, strict=True))
    return statistics.median(off), statistics.median(on), loss, statistics.median(fps)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="scene update measurement")
    parser.add_argument("--loop-seconds", type=float, default=1.0, help="per loop round")
    parser.add_argument("--rounds", type=int, default=7, help="off/on rounds of the loop")
    parser.add_argument("--device", default=None, help="mock or sim (default: sim if built)")
    parser.add_argument("--no-browser", action="store_true", help="measure without chromium")
    parser.add_argument("--rate", type=float, default=60.0, help="the view's frame cap, Hz")
    args = parser.parse_args(argv)
    description = RobotDescription.default()
    device = args.device
    if device is None:
        try:
            import arborist._firmware  # noqa: F401

            device = "sim"
        except ImportError:
            device = "mock"

    load = os.getloadavg()[0]
    print(f"live view benchmark ({os.cpu_count()} cores, load average {load:.1f})")
    print("1. scene updates/s sustained (arm move + one node recoloured per update)")
    rate = bench_updates(description, args.seconds, not args.no_browser)
    print(f"  scene updates/s: {rate:.0f}   (target >= 60)  {'OK' if rate >= 60 else 'MISSED'}")

    print(f"2. control-loop rate on the '{device}' device, view off vs on ({args.rate:g} Hz cap)")
    off, on, loss, fps = bench_loop(device, args.loop_seconds, args.rounds, args.rate)
    print(f"  loop rate, view off: {off:.0f} iterations/s")
    print(f"  loop rate, view on:  {on:.0f} iterations/s")
    print(f"  loss: {loss:.1f} %   (target <= 5 %)  {'OK' if loss <= 5.0 else 'MISSED'}")
    print(f"  view frames/s while the loop ran flat out: {fps:.0f} (cap {args.rate:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark of the live view: scene updates per second, and the control loop with the view on/off.

    python bench/bench_view.py [--seconds 3] [--rounds 100] [--loop-seconds 0.1] [--rate 60]
                               [--device mock|sim] [--no-browser] [--scene-here] [--short]

1. Scene updates/s sustained: a real meshcat server (and, when chromium is installed, a headless
   browser connected to it, so every command also goes out over the websocket); each update moves
   the arm and recolours one tree node. Target >= 60 updates/s.
2. Control-loop rate: a mission-shaped loop (tick a 20-node py_trees tree, read the robot status,
   send a setpoint, step 1 ms of robot time, build the tick snapshot) on the device, as fast as it
   goes, with a no-op tick observer (view off) and the LiveView (view on, 60 Hz cap). Rounds
   run off, on and an A/A control (a second no-op observer) back to back in rotating order; the
   loss is the median of the per-round losses (quartiles printed as the spread), and the
   control's median "loss" shows the noise floor of that figure. Target: <= 5 % loss of loop
   rate. The parts are short (0.1 s) and many (100 rounds): this shared machine's speed swings by
   tens of per cent over seconds, adjacent short parts mostly see the same speed, and many of
   them narrow the median (an A/A test on a quiet host: 20 rounds of 0.5 s gave a median of
   10.3 %, 100 of 0.1 s -0.6 %). Also printed: the view's frames/s meanwhile and its CPU cost in
   this process per frame drawn (the observer on the loop's thread plus any publisher thread).
   `--scene-here` runs the Scene in this process on a publisher thread (the design before the
   feeder owned it), for comparison.

--short: a smoke run for the suite (0.5 s of updates, 3 rounds of 0.2 s, no browser).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import py_trees
from _interleave import quartiles, rotated

from arborist.robot import RobotDescription
from arborist.view import LiveView, TreeLayout
from arborist.view.backend import MeshcatSink, RecordingSink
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


def _other_threads_cpu_s() -> float:
    """CPU time (s) of this process's threads other than the caller's (the view's, if any)."""
    me = threading.get_ident()
    total = 0.0
    for thread in threading.enumerate():
        if thread.ident is not None and thread.ident != me:
            with contextlib.suppress(OSError):
                total += time.clock_gettime(time.pthread_getcpuclockid(thread.ident))
    return total


def _timed_loop(robot, seconds: float, observer) -> tuple[float, int]:
    """Run the loop with `observer` timed: (CPU s spent in it and its timing, calls)."""
    spent = [0.0, 0]

    def timed(snapshot) -> None:
        begin = time.thread_time()
        observer(snapshot)
        spent[0] += time.thread_time() - begin
        spent[1] += 1

    control_loop(robot, seconds, [timed])
    return spent[0], spent[1]


def view_cost(robot, view: LiveView, seconds: float, parts: int = 5) -> tuple[float, float, float]:
    """The view's in-process CPU cost while the loop runs flat out.

    Returns (µs of CPU per frame drawn, µs per observer call, frames drawn/s): the CPU the
    observer takes on the loop's thread (less the timing's own cost, measured on an observer
    that only keeps the snapshot, in alternating parts) plus what any other thread of this
    process (a publisher thread) uses, per frame the view drew; medians over `parts` parts.
    """
    kept: list = [None]

    def keep(snapshot) -> None:  # the view keeps the last snapshot: freeing the one before
        kept[0] = snapshot  # falls in its timed window, so it falls in the baseline's too

    per_frame, per_call, rates = [], [], []
    for _ in range(parts):
        overhead_s, calls = _timed_loop(robot, seconds / parts, keep)
        per_call_overhead_s = overhead_s / max(1, calls)
        view.flush()
        frames, others = view.stats.frames, _other_threads_cpu_s()
        start = time.perf_counter()
        spent_s, calls = _timed_loop(robot, seconds / parts, view)
        view.flush()
        elapsed = time.perf_counter() - start
        drawn = max(1, view.stats.frames - frames)
        observer_s = spent_s - calls * per_call_overhead_s
        cpu_s = observer_s + _other_threads_cpu_s() - others
        per_frame.append(1e6 * cpu_s / drawn)
        per_call.append(1e6 * observer_s / max(1, calls))
        rates.append(drawn / elapsed)
    return statistics.median(per_frame), statistics.median(per_call), statistics.median(rates)


def bench_loop(
    device: str, seconds: float, rounds: int, rate_hz: float, scene_here: bool = False
) -> dict[str, float]:
    """Loop rates with the view off and on, the paired loss, and the view's costs meanwhile.

    Both sides have a tick observer, since `arborist run` always has one (the terminal view):
    off, a no-op observer; on, the LiveView; ctl, a second no-op observer (an A/A control: its
    "loss" against off is the noise floor). Each round runs the three back to back, in rotating
    order so slow drifts of the machine's load cancel, and the loss is the median of the
    per-round losses, with their quartiles as the spread: other processes on the cores hit the
    parts of a round alike, but not every round alike.
    """
    from arborist.drivers.homing import connect_homed

    def no_view(snapshot) -> None:
        return None

    def control(snapshot) -> None:  # a second no-op: the A/A control shows the noise floor
        return None

    off, on, ctl = [], [], []
    on_frames, on_seconds = 0, 0.0
    if scene_here:
        view = LiveView(rate_hz=rate_hz, sink_factory=lambda: RecordingSink(keep_commands=False))
    else:
        view = LiveView(rate_hz=rate_hz)
    view.start()
    try:
        with connect_homed(device) as robot:  # a fresh arm, homed
            control_loop(robot, 0.3, [no_view])  # warm up
            control_loop(robot, 0.3, [view])
            for k in range(rounds):
                order = rotated(k)
                for side in order:
                    if side == "off":
                        off.append(control_loop(robot, seconds, [no_view]))
                    elif side == "ctl":
                        ctl.append(control_loop(robot, seconds, [control]))
                    else:
                        frames = view.stats.frames
                        start = time.perf_counter()
                        on.append(control_loop(robot, seconds, [view]))
                        elapsed = time.perf_counter() - start
                        on_frames += view.stats.frames - frames
                        on_seconds += elapsed
            per_frame_us, per_call_us, cost_fps = view_cost(robot, view, 4.0)
        view.flush()
        stats = view.stats
        print(
            f"  view: {stats.published} values published, {stats.frames} frames, "
            f"{stats.messages} meshcat commands, {stats.coalesced} coalesced, error={stats.error}"
        )
        for name, rates in (("off", off), ("on", on), ("ctl", ctl)):
            q1, q3 = quartiles(rates)
            print(f"  rounds, {name + ':':4} quartiles {q1:.0f} .. {q3:.0f} iterations/s")
    finally:
        view.close()
    losses = [100.0 * (a - b) / a for a, b in zip(off, on, strict=True)]
    noise = [100.0 * (a - b) / a for a, b in zip(off, ctl, strict=True)]
    loss_q1, loss_q3 = quartiles(losses)
    noise_q1, noise_q3 = quartiles(noise)
    return {
        "off": statistics.median(off),
        "on": statistics.median(on),
        "loss": statistics.median(losses),
        "loss_q1": loss_q1,
        "loss_q3": loss_q3,
        "noise": statistics.median(noise),
        "noise_q1": noise_q1,
        "noise_q3": noise_q3,
        "fps": on_frames / max(on_seconds, 1e-9),
        "per_frame_us": per_frame_us,
        "per_call_us": per_call_us,
        "cost_fps": cost_fps,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="scene update measurement")
    parser.add_argument("--loop-seconds", type=float, default=0.1, help="per part of a round")
    parser.add_argument("--rounds", type=int, default=100, help="off/on/control rounds of the loop")
    parser.add_argument("--device", default=None, help="mock or sim (default: sim if built)")
    parser.add_argument("--no-browser", action="store_true", help="measure without chromium")
    parser.add_argument("--rate", type=float, default=60.0, help="the view's frame cap, Hz")
    parser.add_argument(
        "--scene-here", action="store_true", help="run the Scene in this process (comparison)"
    )
    parser.add_argument("--short", action="store_true", help="a quick smoke run")
    args = parser.parse_args(argv)
    if args.short:
        args.seconds, args.rounds, args.loop_seconds, args.no_browser = 0.5, 3, 0.2, True
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    for flag, value in (("--seconds", args.seconds), ("--loop-seconds", args.loop_seconds),
                        ("--rate", args.rate)):  # fmt: skip
        if not (value > 0 and math.isfinite(value)):
            parser.error(f"{flag} must be a positive number, got {value}")
    if args.device not in (None, "mock", "sim"):
        parser.error(f"--device must be mock or sim, got {args.device!r}")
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

    where = "this process, publisher thread" if args.scene_here else "feeder process"
    print(
        f"2. control-loop rate on the '{device}' device, view off vs on ({args.rate:g} Hz cap, "
        f"scene in the {where})"
    )
    r = bench_loop(device, args.loop_seconds, args.rounds, args.rate, args.scene_here)
    print(f"  loop rate, view off: {r['off']:.0f} iterations/s (median of {args.rounds} rounds)")
    print(f"  loop rate, view on:  {r['on']:.0f} iterations/s")
    verdict = "OK" if r["loss"] <= 5.0 else "MISSED"
    print(
        f"  loss: {r['loss']:.1f} % median of paired rounds, quartiles {r['loss_q1']:.1f} .. "
        f"{r['loss_q3']:.1f} %   (target <= 5 %)  {verdict}"
    )
    print(
        f"  A/A control, no-op vs no-op observer: {r['noise']:.1f} % median, quartiles "
        f"{r['noise_q1']:.1f} .. {r['noise_q3']:.1f} % (the noise floor of the loss above)"
    )
    print(
        f"  view frames/s while the loop ran flat out: {r['fps']:.0f} (cap {args.rate:g}; counted "
        "inside the parts: a frame still being drawn as one ends is not)"
    )
    print(
        f"  view CPU in this process: {r['per_frame_us']:.0f} us per frame drawn "
        f"({r['per_call_us']:.2f} us per tick observed, {r['cost_fps']:.0f} frames/s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

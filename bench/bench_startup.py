"""Start-up time of the `arborist` command as whole processes, beside a bare `python -c pass`.

    python bench/bench_startup.py [--rounds 10] [--short]

Each round runs every command once, in turn (interleaved, so load on this shared machine hits
them alike); the figure is the median wall time over the rounds, with the ratio to the bare
interpreter. Targets: `arborist --help` <= 0.15 s, `arborist validate missions/sort.yaml` <= 0.25 s,
set where a bare interpreter started in 0.023 s; here it takes 0.036-0.070 s from run to run (its
site packages' .pth files alone import certifi and the editable-install finder), so each target is
also judged as that ratio to the bare interpreter of the same run. Beside them, the interpreter
importing only numpy, py_trees and PyYAML, the libraries validation needs (the world check
computes with numpy; plugin nodes are py_trees behaviours): the floor under `validate`, and
what validate takes above it (arborist's own imports, parsing and checks).
Bytecode caches are on, as in a normal install: this machine's environment sets
PYTHONDONTWRITEBYTECODE, which would add the compiling of every module (~0.07 s) to each run, so
the children run without it after one warm-up run that writes the caches.
Also prints the heavy modules each command imported (numpy, OpenCV, scipy, py_trees, ...), read
from `python -X importtime`, so a regression shows which import came back.

Then YAML parsing in this process: `parse_yaml` with libyaml's C parser (`FAST_LOADER`) against
PyYAML's pure-Python loader, on the shipped mission, robot, world and camera files and on a
generated 10 000-node mission (1000 with --short), interleaved, best of the repeats.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from arborist import yamlsource

ROOT = Path(__file__).resolve().parents[1]
ISSUE_BARE_S = 0.023
"""`python -c pass` on the machine where the targets were set (issue #14): 0.25 s was 10.9x it."""
HEAVY = ("numpy", "cv2", "scipy", "scipy.optimize", "py_trees", "meshcat", "matplotlib", "yaml")


def arborist_command() -> list[str]:
    """The installed `arborist` script beside this interpreter, else `python -m arborist`."""
    script = Path(sys.executable).with_name("arborist")
    if script.exists():
        return [str(script)]
    found = shutil.which("arborist")
    return [found] if found else [sys.executable, "-m", "arborist"]


CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall_s(command: list[str]) -> float:
    """Wall time of one run of the command, s; exits if it fails."""
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, check=False, env=CHILD_ENV)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.decode()[-500:]}")
    return elapsed


def heavy_imports(args: list[str]) -> list[str]:
    """The HEAVY modules `python -X importtime -m arborist ARGS` imports."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "arborist", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        env={**CHILD_ENV, "PYTHONWARNINGS": "ignore"},
    )
    names = {line.rsplit("|", 1)[-1].strip() for line in done.stderr.splitlines()}
    return [name for name in HEAVY if name in names]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=10, help="runs of each command (median)")
    parser.add_argument("--short", action="store_true", help="3 rounds: a smoke run")
    args = parser.parse_args()
    rounds = 3 if args.short else args.rounds
    arborist = arborist_command()
    commands = {
        "python -c pass": ([sys.executable, "-c", "pass"], None, None),
        "python -c 'import numpy, py_trees, yaml'": (
            [sys.executable, "-c", "import numpy, py_trees, yaml"],
            None,
            None,
        ),
        "arborist --help": ([*arborist, "--help"], 0.15, ["--help"]),
        "arborist validate missions/sort.yaml": (
            [*arborist, "validate", "missions/sort.yaml"],
            0.25,
            ["validate", "missions/sort.yaml"],
        ),
    }
    samples: dict[str, list[float]] = {name: [] for name in commands}
    for command, _, _ in commands.values():
        wall_s(command)  # warm-up: writes the bytecode caches
    for _ in range(rounds):
        for name, (command, _, _) in commands.items():
            samples[name].append(wall_s(command))
    bare = statistics.median(samples["python -c pass"])
    floor = statistics.median(samples["python -c 'import numpy, py_trees, yaml'"])
    load = os.getloadavg()[0]
    print(
        f"start-up, median of {rounds} interleaved runs as whole processes "
        f"({os.cpu_count()} cores, load average {load:.1f})"
    )
    for name, (_, target, importtime_args) in commands.items():
        median = statistics.median(samples[name])
        line = f"  {name:<42} {median:6.3f} s  {median / bare:5.1f}x bare python"
        if target is not None:
            verdict = "meets" if median <= target else "MISSES"
            scaled = target / ISSUE_BARE_S
            line += (
                f"   target <= {target:.2f} s: {verdict}; as a ratio, <= {scaled:.1f}x bare: "
                f"{'meets' if median / bare <= scaled else 'MISSES'}"
            )
        print(line)
        if name.startswith("python -c 'import"):
            print("    (the libraries validate cannot do without: its floor on this machine)")
        if name.startswith("arborist validate") and target is not None:
            print(
                f"    arborist's own part (validate less its floor): {median - floor:.3f} s; "
                f"the floor alone is {floor / target:.0%} of the target"
            )
        if importtime_args is not None:
            print(f"    heavy imports: {', '.join(heavy_imports(importtime_args)) or 'none'}")
    yaml_figures(args.short)


def big_mission(nodes: int) -> str:
    """A valid-looking mission text with `nodes` leaves under one sequence."""
    lines = ["name: big", "tree:", "  sequence:"]
    lines += [f"    - wait: {{name: step {i}, seconds: 0.{i % 10}}}" for i in range(nodes)]
    return "\n".join(lines) + "\n"


def parse_ms(texts: list[str], loader: type | None, repeats: int) -> float:
    """Best time to parse all texts with that FAST_LOADER (None: pure Python), ms."""
    saved, yamlsource.FAST_LOADER = yamlsource.FAST_LOADER, loader
    try:
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            for text in texts:
                yamlsource.parse_yaml(text)
            best = min(best, (time.perf_counter() - start) * 1000.0)
        return best
    finally:
        yamlsource.FAST_LOADER = saved


def yaml_figures(short: bool) -> None:
    """C parser against pure Python on the shipped files and a big mission, interleaved."""
    fast = yamlsource.fast_loader_class()
    if fast is None:
        print("YAML: PyYAML has no libyaml here; every file is parsed in pure Python")
        return
    files = sorted((ROOT / "missions").rglob("*.yaml")) + sorted(
        (ROOT / "arborist" / "data").glob("*.yaml")
    )
    nodes = 1000 if short else 10_000
    cases = {
        f"{len(files)} shipped YAML files": [f.read_text(encoding="utf-8") for f in files],
        f"a {nodes}-node mission": [big_mission(nodes)],
    }
    print("YAML parsing (parse_yaml, values and marks), best of interleaved repeats")
    for name, texts in cases.items():
        pure = c_parser = float("inf")
        for _ in range(2 if short else 5):
            pure = min(pure, parse_ms(texts, None, 1))
            c_parser = min(c_parser, parse_ms(texts, fast, 1))
        print(
            f"  {name:<30} pure Python {pure:8.1f} ms  C parser {c_parser:8.1f} ms  "
            f"{pure / c_parser:4.1f}x faster"
        )


if __name__ == "__main__":
    main()

"""`arborist tune`: step responses of a joint, their metrics, a PNG and a CSV; `--auto` tunes a
gain schedule by payload class on the simulator and writes it to a robot description copy."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from arborist.cli.argtypes import finite, positive, seed
from arborist.cli.outputs import check_writable
from arborist.exitcodes import EXIT_ERROR, EXIT_FAILURE, EXIT_OK, EXIT_USAGE


def _gains(text: str):
    from arborist.robot import Gains

    try:
        kp, ki, kd = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected KP,KI,KD, e.g. 60,100,3, got {text!r}"
        ) from None
    if not all(math.isfinite(v) and v >= 0 for v in (kp, ki, kd)):
        raise argparse.ArgumentTypeError(f"gains must be finite and >= 0, got {text!r}")
    return Gains(kp, ki, kd)


def _window(text: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected LOW,HIGH in %, e.g. 10,20, got {text!r}"
        ) from None
    if not 0 <= low < high:
        raise argparse.ArgumentTypeError(f"need 0 <= LOW < HIGH, got {text!r}")
    return low, high


def _grams(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected grams, got {text!r}") from None
    if not (math.isfinite(value) and 0 <= value <= 5000):
        raise argparse.ArgumentTypeError(f"payload must be 0..5000 g, got {text!r}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `tune` to the command line."""
    tune = subparsers.add_parser(
        "tune",
        help="PID step responses and metrics; --auto tunes a gain schedule by payload",
        description="Run step responses on a joint (sim or the real board), print rise time "
        "(10-90 %), overshoot, settling time (2 % band, at least 0.005 rad) and steady-state "
        "error, and write a PNG plot and a CSV. With --auto, search gains on the simulator for "
        "each payload class and write them to a robot description as its gain_schedule. "
        "See docs/tuning.md.",
    )
    tune.add_argument("--robot", default="rbe3001", help="built-in robot name or description file")
    tune.add_argument("--device", choices=("sim", "hid"), default="sim", help="sim (default) | hid")
    tune.add_argument("--joint", help="base | shoulder | elbow | 0..2 (--auto default: all)")
    tune.add_argument(
        "--step", type=finite, default=None,
        help="step size, deg, signed (step tests 20; --auto 5.73, i.e. 0.1 rad)",
    )  # fmt: skip
    tune.add_argument(
        "--payload",
        type=_grams,
        default=0.0,
        help="payload in the gripper, g (sim hangs it; on hid, put it there yourself) (0)",
    )
    tune.add_argument(
        "--gains",
        type=_gains,
        action="append",
        help="KP,KI,KD for the joint (servo command per rad: 1/rad, 1/(rad·s), s/rad); repeat "
        "to compare "
        "(default: the description's gains)",
    )
    gc = tune.add_mutually_exclusive_group()
    gc.add_argument(
        "--gravity-comp",
        dest="gravity_comp",
        action="store_const",
        const=True,
        help="gravity feed-forward on (default: run with and without)",
    )
    gc.add_argument(
        "--no-gravity-comp",
        dest="gravity_comp",
        action="store_const",
        const=False,
        help="gravity feed-forward off",
    )
    tune.add_argument("--duration", type=positive, default=1.5, help="record length, s (1.5)")
    tune.add_argument("--seed", type=seed, default=0, help="simulator noise seed (0)")
    tune.add_argument("--plot", help="PNG to write (tune-JOINT.png; --auto: tune-auto.png)")
    tune.add_argument("--csv", help="CSV to write (tune-JOINT.csv; --auto: tune-auto.csv)")
    tune.add_argument(
        "--manual",
        action="store_true",
        help="walk the seed's procedure on --joint: kp alone to 10-20 %% overshoot on a 0.1 rad "
        "step, then ki, then kd; prints every try and plots the walk",
    )
    auto = tune.add_argument_group("auto-tuning (simulator only)")
    auto.add_argument("--auto", action="store_true", help="search a gain schedule")
    auto.add_argument(
        "--classes",
        default="empty:0,light:100,heavy:250",
        help="payload classes NAME:MAX_G,... (empty:0,light:100,heavy:250)",
    )
    auto.add_argument(
        "--overshoot",
        type=_window,
        default=(0.0, 10.0),
        help="target overshoot window of the final gains, %% (0,10: a stable response)",
    )
    auto.add_argument(
        "--settling", type=positive, default=0.3, help="target settling time, s (0.3)"
    )
    auto.add_argument(
        "--budget", type=int, default=None, help="simulated candidates per joint and class (24)"
    )
    auto.add_argument(
        "--both-directions",
        action="store_true",
        help="judge each candidate by the worse of the step and its mirror",
    )
    out = auto.add_mutually_exclusive_group()
    out.add_argument("--output", "-o", help="description file to write (a copy with the schedule)")
    out.add_argument(
        "--in-place",
        action="store_true",
        help="write the schedule into the --robot file itself (a path, not a built-in name)",
    )
    tune.set_defaults(handler=run_tune)


def _error(message: str, status: int = EXIT_USAGE) -> int:
    """Print one line and return the status (default: the request is wrong, 2)."""
    print(f"arborist tune: {message}", file=sys.stderr)
    return status


def run_tune(args: argparse.Namespace) -> int:
    """Dispatch to a manual step test or the auto-tuner; errors are one line: exit 2 for a
    wrong request or description, 3 for the device, 1 when the tuning did not find its gains."""
    from arborist.drivers import DeviceError
    from arborist.robot import RobotDescriptionError, load_robot
    from arborist.tuning import GainScheduleError

    try:
        for option, path in (("--plot", args.plot), ("--csv", args.csv)):
            check_writable(option, path)
        description = load_robot(args.robot)
        if args.auto and args.manual:
            return _error("--manual and --auto do not go together")
        if args.auto:
            return _run_auto(args, description)
        if args.manual:
            return _run_procedure(args, description)
        return _run_manual(args, description)
    except DeviceError as error:
        return _error(str(error), EXIT_ERROR)
    except (RobotDescriptionError, GainScheduleError, ValueError) as error:
        return _error(str(error))
    except OSError as error:  # a plot or table that could not be written after all
        return _error(f"{error.filename or ''}: {error.strerror or error}".lstrip(": "))


def _connect(args: argparse.Namespace, description):
    """The arm to step: the board (calibrated), or a fresh simulated arm homed at power-up."""
    from arborist.drivers.homing import connect_homed
    from arborist.robot import builtin_robot_path

    if args.device == "hid":
        return connect_homed("hid", robot=description)
    builtin = Path(description.source).resolve() == builtin_robot_path().resolve()
    return connect_homed("sim", robot=None if builtin else description, seed=args.seed, poll_ms=2)


def _run_manual(args: argparse.Namespace, description) -> int:
    from arborist.tuning import StepTest, joint_index, run_step
    from arborist.tuning.report import (
        METRIC_HEADERS,
        format_table,
        metric_cells,
        plot_steps,
        write_csv,
    )
    from arborist.tuning.response import DEFAULT_STEP_DEG

    if args.output or args.in_place:
        return _error("--output and --in-place go with --auto")
    if args.step is None:
        args.step = DEFAULT_STEP_DEG
    joint = joint_index(description, args.joint if args.joint is not None else "shoulder")
    name = description.joints[joint].name
    gain_sets = args.gains or [description.joints[joint].gains]
    feed_forward = [True, False] if args.gravity_comp is None else [args.gravity_comp]
    tests = [
        StepTest(
            joint=joint,
            step_rad=math.radians(args.step),
            gains=gains,
            gravity_compensation=gc,
            payload_kg=args.payload / 1000.0,
            duration_s=args.duration,
        )
        for gains in gain_sets
        for gc in feed_forward
    ]
    for test in tests:  # check every pose before anything moves
        test.poses(description)
    if args.device == "hid" and args.payload > 0:
        print(
            f"hid: the real arm is tuned with whatever it holds; put {args.payload:g} g in the "
            "gripper before running."
        )
    responses = []
    with _connect(args, description) as robot:
        for test in tests:
            responses.append(run_step(robot, test))
    rows = [
        [
            f"{r.gains[0][joint]:g},{r.gains[1][joint]:g},{r.gains[2][joint]:g}",
            "on" if r.test.gravity_compensation else "off",
            *metric_cells(r),
        ]
        for r in responses
    ]
    band = responses[0].metrics.band_rad
    print(
        f"{name}: {args.step:+g} deg step, payload {args.payload:g} g, {args.device}; "
        f"settling band ±{band:.4f} rad"
    )
    print(format_table(["kp,ki,kd", "gc", *METRIC_HEADERS], rows))
    names = [j.name for j in description.joints]
    plot = plot_steps(
        [(f"{name} {args.step:+g} deg, {args.payload:g} g ({args.device})", responses)],
        args.plot or f"tune-{name}.png",
        torque=True,
    )
    table = write_csv(responses, args.csv or f"tune-{name}.csv", names)
    print(f"wrote {plot} and {table}")
    return EXIT_OK


def _run_procedure(args: argparse.Namespace, description) -> int:
    """Walk the seed's manual procedure (arborist.tuning.procedure) and plot every stage."""
    from arborist.tuning import joint_index
    from arborist.tuning.procedure import PROCEDURE_STEP_RAD, walk
    from arborist.tuning.report import METRIC_HEADERS, format_table, metric_cells, plot_steps

    if args.gains or args.output or args.in_place:
        return _error("--manual finds the gains itself (no --gains, --output or --in-place)")
    joint = joint_index(description, args.joint if args.joint is not None else "shoulder")
    name = description.joints[joint].name
    rows = []

    def on_try(stage: str, response) -> None:
        j = response.joint
        gains = ",".join(f"{g[j]:.4g}" for g in response.gains)
        rows.append([stage, gains, *metric_cells(response)])
        print(f"  {stage:9} kp,ki,kd={gains:20} overshoot {response.metrics.overshoot_pct:5.1f} %")

    print(f"{name}: the manual procedure on a {PROCEDURE_STEP_RAD:g} rad step ({args.device})")
    with _connect(args, description) as robot:
        result = walk(robot, joint, duration_s=args.duration, on_try=on_try)
    print(format_table(["stage", "kp,ki,kd", *METRIC_HEADERS], rows))
    panels = [(f"{name}: {stage.name}", stage.tries) for stage in result.stages]
    plot = plot_steps(
        panels, args.plot or f"tune-manual-{name}.png", columns=len(panels),
        title=f"{name}: kp alone to 10-20 % overshoot, then ki, then kd",
    )  # fmt: skip
    print(f"wrote {plot}")
    for stage in result.stages:
        chosen = stage.gains
        print(f"{stage.name:9}: " + (f"kp={chosen.kp:.4g} ki={chosen.ki:.4g} kd={chosen.kd:.4g}"
                                     if chosen else "nothing met this stage"))  # fmt: skip
    if result.gains is None:
        return _error(f"the procedure stopped at '{result.stages[-1].name}'", EXIT_FAILURE)
    g = result.gains
    print(f"put into your description: gains: {{kp: {g.kp:.4g}, ki: {g.ki:.4g}, kd: {g.kd:.4g}}}")
    return EXIT_OK


def _run_auto(args: argparse.Namespace, description) -> int:
    from arborist.tuning import (
        DEFAULT_BUDGET,
        TuneTarget,
        joint_index,
        parse_classes,
        sim_factory,
        tune_schedule,
        write_schedule,
    )
    from arborist.tuning.procedure import PROCEDURE_STEP_RAD
    from arborist.tuning.schedule import check_output

    if args.device != "sim":
        return _error("--auto runs on the simulator only (--device sim)")
    if args.gains:
        return _error("--gains and --auto do not go together: the search picks the gains")
    if args.in_place:
        named = not args.robot.endswith((".yaml", ".yml")) and not {"/", "\\"} & set(args.robot)
        if named:
            return _error("--in-place needs --robot PATH (a file), not a built-in robot name")
        output = Path(description.source)
    elif args.output:
        output = Path(args.output)
    else:
        return _error("--auto needs --output PATH (or --in-place with --robot PATH)")
    check_output(output)  # before the search, not after it
    budget = DEFAULT_BUDGET if args.budget is None else args.budget
    if budget < 1:
        return _error(f"--budget must be >= 1, got {budget}")
    classes = parse_classes(args.classes)
    joints = None if args.joint is None else (joint_index(description, args.joint),)
    gravity_comp = (
        description.firmware.gravity_compensation
        if args.gravity_comp is None
        else args.gravity_comp
    )
    step_deg = math.degrees(PROCEDURE_STEP_RAD) if args.step is None else args.step
    target = TuneTarget(
        overshoot_pct=args.overshoot,
        settling_s=args.settling,
        step_rad=math.radians(step_deg),
        gravity_compensation=gravity_comp,
        duration_s=max(1.0, 2.0 * args.settling),
        both_directions=args.both_directions,
    )
    names = [j.name for j in description.joints]
    factory = sim_factory(description, args.seed)

    def progress(tuning) -> None:
        best = tuning.best
        state = "meets" if best.meets else "MISSES"
        print(
            f"  {tuning.payload_class.name:>8} {names[tuning.joint]:<9} kp={best.gains.kp:.4g} "
            f"ki={best.gains.ki:.4g} kd={best.gains.kd:.4g}  overshoot "
            f"{best.metrics.overshoot_pct:.1f} %  {state} the target "
            f"({len(tuning.evaluations)} runs)"
        )

    low, high = args.overshoot
    print(
        f"auto-tuning on the simulator: overshoot {low:g}-{high:g} %, settling <= "
        f"{args.settling:g} s, {step_deg:+.3g} deg steps, gravity feed-forward "
        f"{'on' if gravity_comp else 'off'}, {budget} runs per joint and class"
    )
    result = tune_schedule(description, factory, classes, joints, target, budget, progress)
    written = write_schedule(description.source, result.entries, output)
    print(f"wrote the gain schedule ({len(written.gain_schedule)} classes) to {output}")
    _auto_report(args, description, result, target, factory)
    if not result.all_met:
        return _error(
            "some joints did not meet the target (see MISSES above); the schedule "
            "holds the best gains found: try a larger --budget or another window",
            EXIT_FAILURE,
        )
    return EXIT_OK


def _auto_report(args, description, result, target, factory) -> None:
    """Default vs tuned gains, with and without the gravity feed-forward: table, PNG and CSV."""
    import csv

    from arborist.tuning import StepTest, run_step
    from arborist.tuning.report import METRIC_HEADERS, format_table, metric_cells, plot_steps

    names = [j.name for j in description.joints]
    rows, panels, records = [], [], []
    for tuning in result.tunings:
        payload_g = tuning.payload_class.max_payload_g
        runs = []
        for label, gains in (
            ("default", description.joints[tuning.joint].gains),
            ("tuned", tuning.best.gains),
        ):
            for gc in (True, False):
                test = StepTest(
                    joint=tuning.joint,
                    step_rad=target.step_rad,
                    gains=gains,
                    gravity_compensation=gc,
                    payload_kg=payload_g / 1000.0,
                    duration_s=target.duration_s,
                )
                with factory() as robot:
                    response = run_step(robot, test)
                runs.append(response)
                cells = metric_cells(response)
                rows.append(
                    [
                        tuning.payload_class.name,
                        names[tuning.joint],
                        label,
                        "on" if gc else "off",
                        *cells,
                    ]
                )
                m = response.metrics
                records.append(
                    {
                        "payload_class": tuning.payload_class.name,
                        "payload_g": f"{payload_g:g}",
                        "joint": names[tuning.joint],
                        "gains": label,
                        "kp": f"{gains.kp:.6g}",
                        "ki": f"{gains.ki:.6g}",
                        "kd": f"{gains.kd:.6g}",
                        "gravity_compensation": int(gc),
                        **{k: ("" if v is None else f"{v:.6g}") for k, v in m.as_row().items()},
                    }
                )
        panels.append(
            (f"{tuning.payload_class.name} ({payload_g:g} g): {names[tuning.joint]}", runs)
        )
    print(format_table(["class", "joint", "gains", "gc", *METRIC_HEADERS], rows))
    columns = len({t.joint for t in result.tunings})
    plot = plot_steps(
        panels,
        args.plot or "tune-auto.png",
        columns=columns,
        title="default vs tuned gains, gravity feed-forward on and off",
    )
    path = Path(args.csv or "tune-auto.csv")
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(records[0]))
        writer.writeheader()
        writer.writerows(records)
    print(f"wrote {plot} and {path}")

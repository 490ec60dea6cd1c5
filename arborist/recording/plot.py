"""A picture of a run: joints against setpoints, velocities, load cells, gripper, tree, cycles.

    plot_run(load_run("runs/sort-sim-0"), "sort-sim-0.png")

Six panels sharing the time axis (robot time, s), top to bottom: joint angles (solid) against
their setpoints (dashed), joint velocities, load-cell torques, gripper opening, and the tree's
timeline (one row per node, coloured by status over time, with the object being handled
written above it); then a bar per object with the seconds its cycle spent in each stage.
matplotlib's Agg canvas only (no pyplot, no display), imported when called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arborist.recording.reader import RunLog
from arborist.recording.timeline import CYCLE_STAGES, object_cycles, status_spans

PANELS = ("joints", "velocities", "torques", "gripper", "tree", "cycles")
STATUS_COLOURS = {"RUNNING": "#f2a900", "SUCCESS": "#3cb44b", "FAILURE": "#e6194b"}
JOINT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")
STAGE_COLOURS = ("#4e79a7", "#f28e2b", "#59a14f", "#b07aa1")
DPI = 100


@dataclass(frozen=True)
class PlotResult:
    """The PNG written, its size (px) and each panel's box (x0, y0, x1, y1 px from top left)."""

    path: Path
    width_px: int
    height_px: int
    panels: dict[str, tuple[int, int, int, int]]


def plot_run(log: RunLog, path: str | Path, *, title: str | None = None) -> PlotResult:
    """Draw the run into a PNG at `path` (folders created); see the module doc for the panels."""
    from matplotlib.figure import Figure

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = len(log.layout)
    tree_h = max(2.0, 0.22 * rows + 0.6)
    heights = [2.2, 1.6, 1.8, 1.0, tree_h, 0.5 + 0.3 * max(1, len(object_cycles(log)))]
    fig = Figure(figsize=(13, sum(heights) + 1.0), dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(len(PANELS), 1, height_ratios=heights)
    axes = {}
    axes["joints"] = fig.add_subplot(grid[0])
    for k, name in enumerate(PANELS[1:5], start=1):
        axes[name] = fig.add_subplot(grid[k], sharex=axes["joints"])
    axes["cycles"] = fig.add_subplot(grid[5])
    tel = log.telemetry
    t = tel.time_s
    for j in range(3):
        c = JOINT_COLOURS[j]
        axes["joints"].plot(t, np.degrees(tel.q_rad[:, j]), color=c, lw=1.2, label=f"q{j}")
        axes["joints"].plot(
            t,
            np.degrees(tel.setpoint_rad[:, j]),
            color="k",
            lw=0.8,
            ls=(0, (3, 3)),
            alpha=0.6,
            label="setpoints" if j == 0 else None,
        )
        axes["velocities"].plot(t, np.degrees(tel.qd_rad_s[:, j]), color=c, lw=0.9, label=f"qd{j}")
        axes["torques"].plot(t, tel.torque_nm[:, j], color=c, lw=0.9, label=f"joint {j}")
    axes["gripper"].plot(t, tel.gripper_opening, color="#8e44ad", lw=1.2)
    axes["gripper"].fill_between(t, 0, tel.gripper_opening, color="#8e44ad", alpha=0.15, lw=0)
    axes["gripper"].set_ylim(-0.05, 1.05)
    labels = {
        "joints": "joint angle, deg",
        "velocities": "velocity, deg/s",
        "torques": "load cell, N·m",
        "gripper": "gripper\n0 closed, 1 open",
    }
    for name, label in labels.items():
        ax = axes[name]
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
        if name != "gripper":
            ax.legend(fontsize=7, loc="upper right", ncols=6)
    axes["joints"].set_title("joint angles (colours) against their setpoints (dashed)", fontsize=10)
    _draw_tree(axes["tree"], log)
    _draw_cycles(axes["cycles"], log)
    end = log.end_s
    if end > 0:
        axes["joints"].set_xlim(0.0, end)
    for name in PANELS[:4]:
        axes[name].tick_params(labelbottom=False)
    axes["tree"].set_xlabel("robot time, s")
    report = log.report or {}
    heading = title or (
        f"{(log.inputs or {}).get('mission', log.path.stem)}: {report.get('outcome', 'no report')}"
        f"  ({end:.1f} s robot time{'' if log.complete else ', recording cut short'})"
    )
    fig.suptitle(heading, fontsize=12)
    fig.savefig(path, dpi=DPI, format="png")  # a PNG whatever the name ends with
    width, height = (round(v) for v in fig.get_size_inches() * DPI)
    boxes = {}
    for name, ax in axes.items():
        box = ax.get_position()
        boxes[name] = (
            int(box.x0 * width),
            int((1 - box.y1) * height),
            math.ceil(box.x1 * width),
            math.ceil((1 - box.y0) * height),
        )
    return PlotResult(path, width, height, boxes)


def _draw_tree(ax, log: RunLog) -> None:
    """One row per node (pre-order, indented by depth), a bar per status span."""
    rows = len(log.layout)
    for span in status_spans(log):
        colour = STATUS_COLOURS.get(span.status)
        if colour is None:
            continue
        width = max(span.end_s - span.start_s, 0.02)
        ax.barh(rows - 1 - span.node, width, left=span.start_s, height=0.7, color=colour, lw=0)
    names = [
        "  " * int(n.get("depth", 0)) + f"{n.get('name', '?')} ({n.get('type', '?')})"
        if n.get("name") != n.get("type")
        else "  " * int(n.get("depth", 0)) + str(n.get("name", "?"))
        for n in log.layout
    ]
    ax.set_yticks(range(rows), names[::-1], fontsize=8, family="monospace")
    ax.set_ylim(-0.6, rows + 0.9)
    changes = log.current_object
    end = log.end_s
    for k, (start, obj) in enumerate(changes):
        stop = changes[k + 1][0] if k + 1 < len(changes) else end
        if obj is None:
            continue
        shade = "#000000" if k % 2 else "#777777"
        ax.axvspan(start, stop, color=shade, alpha=0.05, lw=0)
        ax.text((start + stop) / 2, rows + 0.2, obj, ha="center", va="center", fontsize=8)
    for status, colour in STATUS_COLOURS.items():
        ax.barh(-10, 0, color=colour, label=status.lower())
    ax.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncols=3, frameon=False)
    ax.set_title(
        "tree: one row per node, coloured by status; the object handled above", fontsize=10
    )
    ax.grid(axis="x", alpha=0.3)


def _draw_cycles(ax, log: RunLog) -> None:
    """A stacked bar per object: seconds in approach, grasp, weigh, place."""
    cycles = object_cycles(log)
    objects = list(cycles)
    left = np.zeros(len(objects))
    for stage, colour in zip(CYCLE_STAGES, STAGE_COLOURS, strict=True):
        seconds = np.array([cycles[o][stage] for o in objects])
        ax.barh(range(len(objects)), seconds, left=left, color=colour, label=stage, height=0.6)
        for y, (x, w) in enumerate(zip(left, seconds, strict=True)):
            if w > 0.25:
                ax.text(x + w / 2, y, f"{w:.1f}", ha="center", va="center", fontsize=7)
        left += seconds
    ax.set_yticks(range(len(objects)), objects, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("seconds of the object's cycle", fontsize=9)
    ax.set_title("per object: time in each stage of its cycle (retries add up)", fontsize=10)
    ax.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncols=4, frameon=False)
    ax.grid(axis="x", alpha=0.3)
    if not objects:
        ax.text(0.5, 0.5, "no object was handled", transform=ax.transAxes, ha="center")

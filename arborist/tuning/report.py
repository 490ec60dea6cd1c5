"""Step responses as people read them: a metrics table, a PNG plot (matplotlib, Agg) and a CSV."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from arborist.tuning.response import StepResponse

METRIC_HEADERS = ("rise s", "overshoot %", "settling s", "ss error mrad")


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def metric_cells(response: StepResponse) -> list[str]:
    """Rise time, overshoot, settling time ('-': not settled) and steady-state error, as text."""
    m = response.metrics
    return [
        _fmt(m.rise_time_s),
        _fmt(m.overshoot_pct, 1),
        _fmt(m.settling_time_s),
        _fmt(m.steady_state_error_rad * 1000.0, 2),
    ]


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text table, columns right-aligned except the first."""
    widths = [max(len(str(c)) for c in col) for col in zip(headers, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        first = str(cells[0]).ljust(widths[0])
        rest = [str(c).rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest]).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def write_csv(
    responses: Sequence[StepResponse], path: str | Path, joint_names: Sequence[str]
) -> Path:
    """One row per sample of every response (long format); SI units in the column names."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = [
        f"{quantity}_{name}_{unit}"
        for quantity, unit in (("q", "rad"), ("qd", "rad_s"), ("torque", "nm"))
        for name in joint_names
    ]
    header = [
        "run",
        "device",
        "joint",
        "gravity_compensation",
        "payload_g",
        "kp",
        "ki",
        "kd",
        "t_s",
        "target_rad",
        *state,
    ]
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for run, r in enumerate(responses):
            j = r.joint
            fixed = [
                run,
                r.device,
                joint_names[j],
                int(r.test.gravity_compensation),
                f"{r.test.payload_kg * 1000.0:g}",
                f"{r.gains[0][j]:.6g}",
                f"{r.gains[1][j]:.6g}",
                f"{r.gains[2][j]:.6g}",
            ]
            values = np.hstack((r.q_rad, r.qd_rad_s, r.torque_nm))
            for t, row in zip(r.t_s, values, strict=True):
                writer.writerow(
                    [*fixed, f"{t:.4f}", f"{r.target_rad[j]:.6f}", *(f"{v:.6g}" for v in row)]
                )
    return path


def plot_steps(
    panels: Sequence[tuple[str, Sequence[StepResponse]]],
    path: str | Path,
    *,
    columns: int = 1,
    torque: bool = False,
    title: str | None = None,
) -> Path:
    """A PNG of step responses: one panel per (title, responses), joint angle in degrees against
    time, with the target and its settling band; `torque` adds the joint torque the load cell
    reads under each panel.
    """
    from matplotlib.figure import Figure  # Agg canvas; no pyplot, no global backend state

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = math.ceil(len(panels) / columns)
    per_panel = 2 if torque else 1
    fig = Figure(figsize=(5.0 * columns, (2.2 * per_panel + 0.6) * rows), layout="constrained")
    grid = fig.add_gridspec(
        rows * per_panel, columns, height_ratios=[3, 2] * rows if torque else None
    )
    for index, (panel_title, responses) in enumerate(panels):
        row, col = divmod(index, columns)
        ax = fig.add_subplot(grid[row * per_panel, col])
        ax_t = fig.add_subplot(grid[row * per_panel + 1, col], sharex=ax) if torque else None
        for k, r in enumerate(responses):
            j = r.joint
            colour = f"C{k % 10}"
            ax.plot(r.t_s, np.degrees(r.q_rad[:, j]), color=colour, lw=1.2, label=r.label)
            if ax_t is not None:
                ax_t.plot(r.t_s, r.torque_nm[:, j], color=colour, lw=1.0)
        if responses:
            first = responses[0]
            target = math.degrees(first.target_rad[first.joint])
            band = math.degrees(first.metrics.band_rad)
            ax.axhline(target, color="k", lw=0.8, ls="--")
            ax.axhspan(target - band, target + band, color="k", alpha=0.08, lw=0)
        ax.set_title(panel_title, fontsize=9)
        ax.set_ylabel("angle, deg")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="lower right")
        if ax_t is not None:
            ax_t.set_ylabel("load cell, N·m")
            ax_t.set_xlabel("time since step, s")
            ax_t.grid(alpha=0.3)
        else:
            ax.set_xlabel("time since step, s")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110, format="png")  # a PNG whatever the name ends with
    return path

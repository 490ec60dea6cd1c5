"""A campaign's summary: success rate with its 95 % interval overall and per sweep value, world
and fault kind; failure reasons by code and by node; cycle-time, mass-error and placement-error
distributions; the worst cases, each with the `arborist run` command that reproduces it.

`Summary.of(case_rows, object_rows)` computes it; `print()` shows it in the terminal (rich);
`write(folder)` writes summary.md with PNG plots (matplotlib, Agg) beside it.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arborist.campaign.stats import Rate

__all__ = ["Distribution", "Summary"]

_SEVERITY = {"error": 4, "timeout": 3, "interrupted": 3, "failure": 2, "success": 0}


@dataclass(frozen=True)
class Distribution:
    """Percentiles of a sample (unit in the name of the field it describes)."""

    values: tuple[float, ...]

    @classmethod
    def of(cls, values: Any) -> Distribution:
        return cls(tuple(sorted(float(v) for v in values if v is not None and math.isfinite(v))))

    def percentile(self, q: float) -> float:
        """The q-th percentile (0..100), linear between samples; nan when empty."""
        if not self.values:
            return float("nan")
        import numpy as np

        return float(np.percentile(self.values, q))

    @property
    def mean(self) -> float:
        return sum(self.values) / len(self.values) if self.values else float("nan")

    def describe(self, unit: str, digits: int = 2) -> str:
        if not self.values:
            return "no samples"
        p = [f"{self.percentile(q):.{digits}f}" for q in (5, 50, 95)]
        high = f"{self.values[-1]:.{digits}f}"
        return f"p5 {p[0]}  p50 {p[1]}  p95 {p[2]}  max {high} {unit}  (n={len(self.values)})"


@dataclass
class Summary:
    """The figures of a campaign (see the module docstring)."""

    success: Rate
    by_sweep: dict[str, dict[str, Rate]]
    by_world: dict[str, Rate]
    by_fault: dict[str, Rate]
    outcomes: Counter
    reasons: Counter
    reasons_by_node: Counter
    duration_s: Distribution
    cycle_s: Distribution
    mass_error_g: Distribution
    placement_error_m: Distribution
    worst: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def of(
        cls, cases: list[dict], objects: list[dict], *, sweeps: list[str] = (), worst: int = 5
    ) -> Summary:
        def rate(rows: list[dict]) -> Rate:
            return Rate(sum(1 for r in rows if r["success"]), len(rows))

        by_sweep: dict[str, dict[str, Rate]] = {}
        for name in sweeps:
            groups: dict[str, list[dict]] = {}
            for row in cases:
                value = json.loads(row["params"]).get(name)
                groups.setdefault(json.dumps(value), []).append(row)
            by_sweep[name] = {v: rate(rows) for v, rows in groups.items()}
        by_world: dict[str, list[dict]] = {}
        for row in cases:
            by_world.setdefault(row["world"] or "-", []).append(row)
        kinds = sorted({k for row in cases for k in row["fault_kinds"]})
        by_fault = {"none": rate([r for r in cases if not r["fault_kinds"]])}
        by_fault.update({k: rate([r for r in cases if k in r["fault_kinds"]]) for k in kinds})
        nodes = Counter(n for row in objects for n in row["nodes"])
        nodes.update(row["case_node"] for row in cases if row["case_node"])
        ranked = sorted(
            cases,
            key=lambda r: (
                r["success"],
                -r["objects_wrong"],
                -_SEVERITY.get(r["outcome"], 1),
                -len(r["codes"]),
                -(r["duration_s"] or 0.0),
                r["index"],
            ),
        )
        return cls(
            success=rate(cases),
            by_sweep=by_sweep,
            by_world={w: rate(rows) for w, rows in by_world.items()},
            by_fault=by_fault,
            outcomes=Counter(r["outcome"] for r in cases),
            reasons=Counter(c for r in cases for c in r["codes"]),
            reasons_by_node=nodes,
            duration_s=Distribution.of(r["duration_s"] for r in cases),
            cycle_s=Distribution.of(r["cycle_s"] for r in objects),
            mass_error_g=Distribution.of(r["mass_error_g"] for r in objects),
            placement_error_m=Distribution.of(
                r["placement_error_m"] for r in objects if r["correct"]
            ),
            worst=[_worst_entry(r) for r in ranked[:worst]],
        )

    # ---------------------------------------------------------------- text
    def lines(self) -> list[str]:
        """The summary as plain text lines (what print() shows, without colour)."""
        out = [f"success: {self.success}"]
        out.append("outcomes: " + ", ".join(f"{k} {v}" for k, v in self.outcomes.most_common()))
        for name, rates in self.by_sweep.items():
            out.append(f"by {name}:")
            out += [f"  {value}: {rate}" for value, rate in rates.items()]
        if len(self.by_world) > 1:
            out.append("by world:")
            out += [f"  {world}: {rate}" for world, rate in self.by_world.items()]
        if len(self.by_fault) > 1:
            out.append("by injected fault (cases with it):")
            out += [f"  {kind}: {rate}" for kind, rate in self.by_fault.items() if rate.trials]
        out.append("failure reasons: " + (_counts(self.reasons) or "none"))
        out.append("by node: " + (_counts(self.reasons_by_node) or "none"))
        out.append(f"mission time: {self.duration_s.describe('s')}")
        out.append(f"cycle time per object: {self.cycle_s.describe('s')}")
        out.append(f"mass error (measured - true): {self.mass_error_g.describe('g')}")
        placement_mm = Distribution(tuple(v * 1000 for v in self.placement_error_m.values))
        out.append(f"placement error (sorted objects): {placement_mm.describe('mm')}")
        if self.worst and not self.worst[0]["success"]:
            out.append("worst cases:")
            for entry in self.worst:
                if entry["success"]:
                    break
                out.append(f"  #{entry['index']} seed {entry['seed']}: {entry['what']}")
                out.append(f"    {entry['command']}")
        return out

    def print(self, console: Any = None) -> None:
        """Show the summary in the terminal."""
        from rich.console import Console
        from rich.markup import escape

        console = console or Console()
        for line in self.lines():
            indent = line.startswith(" ")
            console.print(
                escape(line), highlight=False, soft_wrap=True, style=None if indent else "bold"
            )

    # ---------------------------------------------------------------- the page
    def write(self, folder: str | Path, title: str = "Campaign") -> Path:
        """Write summary.md and its PNG plots into `folder`; returns the page's path."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        plots = self._plots(folder)
        body = [f"# {title}", ""]
        body += [f"    {line}" for line in self.lines()]
        body.append("")
        for name, caption in plots:
            body += [f"![{caption}]({name})", ""]
        if self.worst and not self.worst[0]["success"]:
            body += [
                "## Worst cases",
                "",
                "| case | seed | world | what | reproduce |",
                "| --- | --- | --- | --- | --- |",
            ]
            for e in self.worst:
                if e["success"]:
                    break
                body.append(
                    f"| {e['index']} | {e['seed']} | {e['world'] or '-'} | "
                    f"{e['what']} | `{e['command']}` |"
                )
        path = folder / "summary.md"
        path.write_text("\n".join(body) + "\n", encoding="utf-8")
        return path

    def _plots(self, folder: Path) -> list[tuple[str, str]]:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        made = []
        for name, dist, label in (
            ("cycle_time.png", self.cycle_s, "cycle time per object (s)"),
            ("mass_error.png", self.mass_error_g, "mass error, measured - true (g)"),
        ):
            if not dist.values:
                continue
            fig, ax = plt.subplots(figsize=(6, 3.2))
            ax.hist(dist.values, bins=min(40, max(5, len(dist.values) // 5)))
            ax.set_xlabel(label)
            ax.set_ylabel("objects")
            fig.tight_layout()
            fig.savefig(folder / name, dpi=100)
            plt.close(fig)
            made.append((name, label))
        for sweep, rates in self.by_sweep.items():
            name = f"success_by_{sweep.replace('.', '_')}.png"
            fig, ax = plt.subplots(figsize=(6, 3.2))
            labels = list(rates)
            values = [rates[v].value for v in labels]
            lows = [rates[v].value - rates[v].interval[0] for v in labels]
            highs = [rates[v].interval[1] - rates[v].value for v in labels]
            ax.errorbar(range(len(labels)), values, yerr=[lows, highs], fmt="o", capsize=4)
            ax.set_xticks(range(len(labels)), labels)
            ax.set_ylim(0, 1.05)
            ax.set_xlabel(sweep)
            ax.set_ylabel("success rate (95 % CI)")
            fig.tight_layout()
            fig.savefig(folder / name, dpi=100)
            plt.close(fig)
            made.append((name, f"success rate by {sweep}"))
        return made


def _counts(counter: Counter) -> str:
    return ", ".join(f"{k} {v}" for k, v in counter.most_common())


def _worst_entry(row: dict[str, Any]) -> dict[str, Any]:
    codes = Counter(row["codes"])
    what = row["outcome"] + (
        f", {row['objects_wrong']} object(s) wrong" if row["objects_wrong"] else ""
    )
    if codes:
        what += f" ({_counts(codes)})"
    return {
        "index": row["index"],
        "seed": row["seed"],
        "world": row["world"],
        "key": row["key"],
        "outcome": row["outcome"],
        "success": row["success"],
        "what": what,
        "command": row["command"],
    }

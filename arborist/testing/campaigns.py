"""`campaign(...)`: a mission over many seeded worlds and faults, asserted on in a test.

    from arborist.testing import campaign

    def test_sorts_despite_slips(tmp_path):
        result = campaign("missions/sort.yaml", seeds=range(500), faults={"slip": 0.05},
                          folder=tmp_path)
        result.assert_success_rate(at_least=0.99)
        result.assert_reasons(only={"dropped", "grasp_missed"})

It runs an arborist.campaign (the same cases, store and summary as `arborist campaign`) and
returns a `CampaignCheck`: the rows and the summary, with assertions whose failure message
shows the rate with its 95 % interval, the reasons and the worst cases' `arborist run`
commands. `faults` is a fault mix file, or {kind: probability} / {kind: {probability: p,
field: value}} (written into the folder as faults.yaml so the commands can name it).
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from arborist.campaign.result import CampaignResult

__all__ = ["CampaignCheck", "campaign"]


class CampaignCheck(CampaignResult):
    """A finished campaign with assertions (AssertionError with the summary on failure)."""

    def _fail(self, message: str) -> None:
        lines = "\n".join(f"  {line}" for line in self.summary().lines())
        raise AssertionError(f"{message}\ncampaign of {self.spec.mission}:\n{lines}")

    def assert_success_rate(self, at_least: float, *, lower_bound: bool = False) -> None:
        """The success rate is >= at_least (with lower_bound: its 95 % interval's low end)."""
        if not 0.0 <= at_least <= 1.0:
            raise ValueError(f"at_least: expected a rate within 0..1, got {at_least!r}")
        rate = self.summary().success
        measured = rate.interval[0] if lower_bound else rate.value
        if not measured >= at_least:
            what = "the 95 % interval's low end" if lower_bound else "the success rate"
            self._fail(f"expected {what} >= {at_least:.1%}, got {rate}")

    def assert_reasons(
        self, *, only: Iterable[str] | None = None, absent: Iterable[str] = ()
    ) -> None:
        """Every failure reason code seen is in `only` (when given) and none is in `absent`."""
        seen = self.summary().reasons
        problems = []
        if only is not None:
            extra = sorted(set(seen) - set(only))
            if extra:
                problems.append(
                    f"reasons outside {sorted(set(only))}: "
                    + ", ".join(f"{c} x{seen[c]}" for c in extra)
                )
        banned = sorted(set(seen) & set(absent))
        if banned:
            problems.append(
                "reasons that must not occur: " + ", ".join(f"{c} x{seen[c]}" for c in banned)
            )
        if problems:
            self._fail("; ".join(problems))


def campaign(
    mission: str | Path,
    *,
    seeds: Iterable[int] | str = range(20),
    faults: str | Path | dict[str, Any] | None = None,
    worlds: Iterable[str | Path] | None = None,
    sweeps: dict[str, list[Any]] | None = None,
    device: str | None = None,
    workers: int | None = 0,
    folder: str | Path | None = None,
) -> CampaignCheck:
    """Run the campaign and return it with assertions. workers: 0 (default) runs the cases in
    this process; N starts a local Dask cluster of N processes (closed afterwards); None one
    per core. folder: where the rows go (default: a new temporary folder); a folder that
    already holds some of the cases resumes."""
    from arborist.campaign.cases import CampaignSpec
    from arborist.campaign.faultmix import mix_text
    from arborist.campaign.runner import run_campaign

    folder = Path(folder) if folder is not None else Path(tempfile.mkdtemp(prefix="campaign-"))
    if isinstance(faults, dict):
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "faults.yaml"
        path.write_text(mix_text(faults), encoding="utf-8")
        faults = path
    spec = CampaignSpec.build(
        mission,
        seeds=seeds,
        faults=faults,
        worlds=list(worlds) if worlds else None,
        sweeps=sweeps,
        device=device,
    )
    result = run_campaign(spec, folder, workers=workers)
    return CampaignCheck(**vars(result))

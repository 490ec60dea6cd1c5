"""What a campaign returns: its spec, the stored rows, how many cases ran now and were skipped."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["CampaignResult"]


@dataclass
class CampaignResult:
    """The rows of every case of a campaign (those run now and those resumed from the store).

    cases: one dict per case (arborist.campaign.store.case_schema), objects: one per case and
    world object; both sorted by case index. ran / skipped: cases run now / found stored.
    wall_s: wall time of this call, s.
    """

    spec: Any
    folder: Path
    cases: list[dict[str, Any]]
    objects: list[dict[str, Any]]
    ran: int = 0
    skipped: int = 0
    wall_s: float = 0.0

    def summary(self) -> Any:
        """The figures: success rate with CI, reasons, distributions, the worst cases."""
        from arborist.campaign.summary import Summary

        return Summary.of(self.cases, self.objects, sweeps=list(self.spec.sweeps))

    @property
    def cases_per_s(self) -> float:
        """Cases run now per second of wall time (nan when none ran)."""
        return self.ran / self.wall_s if self.ran and self.wall_s > 0 else float("nan")

"""One campaign case on its own: what `arborist run --faults MIX --set node.param=v` runs.

The case is built exactly as a campaign builds it (arborist.campaign.cases: the same fault draw
from the seed, the same overrides) and run through the same `execute`, with the caller's
observers, recording and view; so a case from a summary's worst list, re-run with its printed
command, runs the same faults and settings and ends the same way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from arborist.campaign.cases import CampaignSpec
from arborist.campaign.errors import CampaignError
from arborist.campaign.overrides import parse_set

__all__ = ["run_one"]


def run_one(
    mission: str | Path,
    *,
    seed: int = 0,
    device: str | None = None,
    world: str | Path | None = None,
    faults: str | Path | None = None,
    settings: list[str] = (),
    report_path: str | Path | None = None,
    observers: Any = (),
    record: bool = False,
    view: bool = False,
) -> Any:
    """Run the campaign case for this seed, world, fault mix and `node.param=value` settings;
    the RunResult (report written at report_path, default runs/<mission>-<device>-<seed>.json).
    CampaignError for a bad fault mix, setting or mission."""
    from arborist.campaign.execute import execute
    from arborist.mission.run import default_report_path

    params: dict[str, Any] = {}
    for text in settings:
        name, values = parse_set(text)
        if len(values) != 1:
            raise CampaignError(f"--set {text}: `arborist run` takes one value per parameter")
        params[name] = values[0]
    spec = CampaignSpec.build(
        mission,
        seeds=[seed],
        worlds=[world] if world else None,
        faults=faults,
        sweeps={name: [value] for name, value in params.items()},
        device=device,
    )
    (case,) = spec.cases()
    path = Path(report_path) if report_path else default_report_path(mission, seed, case.device)
    result, _ = execute(
        case, observers=observers, record=record, view=view, report_path=path, echo_warnings=True
    )
    if case.faults:
        result.report.extra["campaign_faults"] = case.faults
        result.report.write(path)
    return result

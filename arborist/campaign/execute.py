"""One case, on a worker: the mission loaded once per process, the faults scripted, the run.

A worker process loads and validates each (mission, world, settings) once and keeps it (a small
LRU cache), so a case costs its run and nothing more. Runs are in memory: no recording, no
view, no report file (`MissionRun(record=False, view=False, report_path=None)`); the rows come
from the RunReport and the simulated world (arborist.campaign.judge). `arborist run --faults
--set` runs its single case through `execute` too, so a campaign's case and its reproduction
command run the same code.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

from arborist.campaign.cases import Case, mission_digest
from arborist.campaign.errors import CampaignError, CaseFailedError

__all__ = ["execute", "load_mission_for", "run_case"]


@lru_cache(maxsize=1)
def _registry() -> Any:
    from arborist.mission import default_registry

    return default_registry()


@lru_cache(maxsize=16)
def _load(mission: str, world: str, params_json: str) -> Any:
    from arborist.campaign.overrides import apply_overrides
    from arborist.mission import validate_mission

    if not Path(mission).is_file():
        raise CampaignError(f"mission: no such file {mission} (from {Path.cwd()})")
    loaded, issues = validate_mission(Path(mission), _registry(), world=world or None)
    if issues:
        shown = "\n".join(str(issue) for issue in issues)
        raise CampaignError(f"{shown}\n{len(issues)} error(s); the mission is invalid")
    apply_overrides(loaded, json.loads(params_json))
    return loaded


def load_mission_for(mission: str, world: str, params: dict[str, Any]) -> Any:
    """The validated Mission with this world ('' for its own) and parameter settings, loaded
    once per process. CampaignError listing every issue when it does not validate."""
    return _load(mission, world, json.dumps(params, sort_keys=True))


def execute(
    case: Case,
    *,
    observers: Any = (),
    record: bool = False,
    view: bool = False,
    report_path: str | Path | None = None,
    echo_warnings: bool = False,
) -> tuple[Any, Any]:
    """Run one case to its end: (RunResult, the finished MissionRun). Never raises for a fault
    in the run (it is the outcome); KeyboardInterrupt stops the arm and propagates.
    echo_warnings: print the set-up's warnings too (a single case run from the command line);
    a campaign's cases keep them in their reports only (every case's arm is homed)."""
    from arborist.campaign.faultmix import apply_faults
    from arborist.mission import MissionRun

    mission = load_mission_for(case.mission, case.world, case.params)
    if mission_digest(mission) != case.mission_digest:
        raise CaseFailedError(
            f"{case.mission}: this machine's copy of the mission differs from the one the "
            f"campaign was started with (worker in {Path.cwd()})"
        )
    run = MissionRun(
        mission,
        device=case.device,
        seed=case.seed,
        report_path=report_path,
        observers=observers,
        view=view,
        record=record,
        # Each case is a freshly powered simulated arm (homed at set-up), never one whose flash
        # an earlier case or run saved: cases stay independent of the order they run in.
        device_options={"persist": False} if case.device == "sim" else None,
        echo_warnings=echo_warnings,
    )
    try:
        run.start()
        apply_faults(case.faults, run.context, run.robot, run.start_s)
        outcome, reason = run.loop()
    except KeyboardInterrupt:
        run.finish("interrupted", "interrupted by the user (Ctrl-C)")
        raise
    except Exception as error:
        return run.fail(error), run
    return run.finish(outcome, reason), run


def run_case(case: Case | dict[str, Any]) -> dict[str, Any]:
    """The task a worker runs: {'case': the case's row, 'objects': its per-object rows}."""
    from arborist.campaign.judge import judge

    if isinstance(case, dict):
        case = Case(**case)
    result, run = execute(case)
    return judge(case, result, run)

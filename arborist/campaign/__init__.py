"""arborist.campaign: one mission over many seeded worlds, fault mixes and parameter settings.

    from arborist.campaign import CampaignSpec, run_campaign

    spec = CampaignSpec.build("missions/sort.yaml", seeds=range(100),
                              faults="missions/campaigns/slips.yaml",
                              sweeps={"grasp.min_opening": [0.05, 0.1]})
    result = run_campaign(spec, "runs/campaign-sort", workers=2)
    print(result.summary().success)        # rate with its 95 % Wilson interval

Modules: cases (the case list and its keys), faultmix (a YAML mix of scripted faults drawn
per case from its seed), overrides (`--set node.param=value`), execute (one case on a worker:
the cached mission, the faults, the run), judge (the referee: rows from the report and the
simulated world's ground truth), store (Parquet part files, resume), runner (Dask: a local
cluster or a scheduler address), stats (Wilson intervals), summary (the figures, the page,
the worst cases with the command that reproduces each). Heavy imports (Dask, pyarrow,
matplotlib, the mission engine) stay inside functions, so importing this package is cheap.
"""

from __future__ import annotations

from arborist.campaign.cases import CampaignSpec, Case
from arborist.campaign.errors import CampaignError
from arborist.campaign.execute import run_case
from arborist.campaign.faultmix import FaultMix, load_fault_mix
from arborist.campaign.result import CampaignResult
from arborist.campaign.runner import run_campaign
from arborist.campaign.stats import Rate, wilson_interval
from arborist.campaign.store import ResultStore
from arborist.campaign.summary import Summary

__all__ = [
    "CampaignError",
    "CampaignResult",
    "CampaignSpec",
    "Case",
    "FaultMix",
    "Rate",
    "ResultStore",
    "Summary",
    "load_fault_mix",
    "run_campaign",
    "run_case",
    "wilson_interval",
]

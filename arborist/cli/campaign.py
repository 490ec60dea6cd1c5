"""`arborist campaign MISSION`: one mission over many seeds, worlds, fault mixes and settings.

    arborist campaign missions/sort.yaml --seeds 0:1000 --faults missions/campaigns/slips.yaml \
        --set grasp.min_opening=0.05,0.1 --workers 2

Results go to --out (default runs/campaign-<mission>/): Parquet rows, summary.md with plots.
Exit codes: 0 the campaign ran (whatever its success rate), 2 bad input, 3 a case could not run
on a worker, 130 interrupted (what finished is stored; the same command resumes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from arborist.cli.argtypes import seed
from arborist.exitcodes import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_USAGE


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the campaign subcommand."""
    p = subparsers.add_parser(
        "campaign", help="run a mission over many seeds, worlds, faults and settings (Dask)"
    )
    p.add_argument("mission", type=Path, help="mission file (YAML)")
    p.add_argument("--seeds", default="0:100", help="START:STOP (STOP excluded), N or N,M,...")
    p.add_argument("--worlds", metavar="GLOB", help="world files (default: the mission's world)")
    p.add_argument("--faults", type=Path, help="fault mix file (YAML; see docs/campaigns.md)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NODE.PARAM=V1,V2,...",
        help="sweep a node parameter over these values (repeatable: a grid)",
    )
    p.add_argument("--sample", type=int, help="run N settings of the grid, drawn at random")
    p.add_argument("--sample-seed", type=seed, default=0, help="seed of --sample (default 0)")
    p.add_argument("--device", choices=("sim", "mock"), help="override the mission's device")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="local worker processes (default: the cores; 0: in this one)"
    )
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask cluster")
    p.add_argument("--out", type=Path, help="results folder (default runs/campaign-<mission>)")
    p.add_argument("--worst", type=int, default=5, help="worst cases to list (default 5)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(handler=_campaign)


def _campaign(args: argparse.Namespace) -> int:
    from arborist.campaign import CampaignError, CampaignSpec, Summary, run_campaign
    from arborist.campaign.cases import expand_worlds
    from arborist.campaign.errors import CaseFailedError
    from arborist.campaign.overrides import parse_set

    out = args.out or Path("runs") / f"campaign-{args.mission.stem}"
    try:
        sweeps = dict(parse_set(text) for text in args.set)
        if len(sweeps) != len(args.set):
            raise CampaignError("--set: a parameter is swept twice")
        spec = CampaignSpec.build(
            args.mission,
            seeds=args.seeds,
            faults=args.faults,
            sweeps=sweeps,
            worlds=expand_worlds(args.worlds) if args.worlds else None,
            sample=args.sample,
            sample_seed=args.sample_seed,
            device=args.device,
        )
        total = len(spec.cases())
        print(f"campaign: {total} cases -> {out}", file=sys.stderr)
        result = run_campaign(
            spec, out, workers=args.workers, scheduler=args.scheduler, progress=args.progress
        )
    except CampaignError as error:
        print(f"arborist: {error}", file=sys.stderr)
        return EXIT_ERROR if isinstance(error, CaseFailedError) else EXIT_USAGE
    except KeyboardInterrupt:
        print(
            f"arborist: interrupted; finished cases are stored in {out}; "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if result.ran:
        print(
            f"ran {result.ran} case(s) in {result.wall_s:.1f} s ({result.cases_per_s:.2f}/s); "
            f"{result.skipped} already stored",
            file=sys.stderr,
        )
    summary = Summary.of(result.cases, result.objects, sweeps=list(spec.sweeps), worst=args.worst)
    summary.print()
    page = summary.write(out, title=f"Campaign: {args.mission}")
    print(f"page: {page}")
    return 0

"""rig sweep: a campaign of runs on Dask, one SQLite row per run, and its summary."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, help="workers of the local cluster (default: one per core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this existing Dask scheduler instead of a local cluster")
    p.add_argument("--out", default="campaigns", help="folder for campaign folders (default campaigns/)")
    p.add_argument("--no-progress", action="store_true", help="no progress display")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", help="campaign spec YAML (see docs/campaigns.md)")
    p.add_argument("--resume", metavar="DIR", help="run only what the campaign in DIR has no result for")
    p.add_argument("--keep-folders", action="store_true", help="keep every run's full folder under DIR/runs")
    p.add_argument("--check", action="store_true",
                   help="validate the spec and print the run count; run nothing")
    add_cluster_arguments(p)


def check_cluster_arguments(args: argparse.Namespace) -> None:
    """--workers and --scheduler, checked once for rig sweep and rig tune."""
    from rig.errors import RigError

    if args.workers is not None and args.workers < 1:
        raise RigError(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise RigError("--workers is for the local cluster; with --scheduler the cluster has its own workers")


def run(args: argparse.Namespace) -> int:
    from rig.campaign import sweep
    from rig.campaign.spec import load_spec
    from rig.campaign.summary import summarize
    from rig.errors import RigError

    check_cluster_arguments(args)
    if bool(args.spec) == bool(args.resume):
        raise RigError("give a spec to start a campaign, or --resume DIR to finish one (not both)")
    if args.spec:
        plan = load_spec(args.spec)
        print(f"{plan.source}: {len(plan.runs)} runs ({len(plan.runs) // len(plan.controllers)} scenarios x "
              f"{len(plan.controllers)} controllers), every config valid")
        if args.check:
            return 0
        folder = sweep.start(plan, Path(args.out))
    else:
        folder = Path(args.resume)
    print(f"campaign folder: {folder}")
    outcome = sweep.run(folder, workers=args.workers, scheduler=args.scheduler,
                        keep_folders=args.keep_folders, progress=not args.no_progress)
    print(sweep.describe(folder))
    report = summarize(folder)
    print(report.text)
    for path in report.files:
        print(f"wrote {path}")
    if outcome.counts["error"] or outcome.counts["pending"]:
        print(f"rig sweep: {outcome.counts['error']} runs failed; `rig sweep --resume {folder}` retries them",
              file=sys.stderr)
        return 1
    return 0

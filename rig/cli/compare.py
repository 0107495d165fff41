"""rig compare: all five controllers, one after the other, and Table 4 beside the paper's."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .run import add_common


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_common(p)


def run(args: argparse.Namespace) -> int:
    from rig.config import load_config
    from rig.experiment.progress import ProgressBar
    from rig.experiment.runner import run_experiment
    from rig.experiment.table4 import CONTROLLERS, format_table

    cfg = load_config(args.config)
    results = {}
    failed = []
    for name in CONTROLLERS:
        result = run_experiment(cfg, controller=name, backend=args.backend, out=args.out, seed=args.seed,
                                duration=args.duration, progress=ProgressBar(name))
        results[name] = result.metrics
        print(f"{name}: {result.folder} ({result.stop.line()})")
        if not result.stop.ok:
            failed.append(name)
        if args.plot:
            from rig.experiment.plots import plot_run

            plot_run(Path(result.folder))
    print()
    print("Table 4 (L2 over the joint-space error, see README):")
    print(format_table(results))
    if failed:
        print(f"rig compare: {', '.join(failed)} did not complete", file=sys.stderr)
        return 1
    return 0

"""rig compare: all five controllers, one after the other, and Table 4 beside the paper's; with --plot,
Figures 10-12 with the five overlaid (one figure per quantity) in a compare folder beside the runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .run import add_common


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_common(p)


def run(args: argparse.Namespace) -> int:
    from rig.errors import RigError
    from rig.experiment.progress import ProgressBar
    from rig.experiment.runner import run_experiment
    from rig.experiment.table4 import CONTROLLERS, format_table, is_paper_task
    from rig.loading import load_config

    if args.backend == "rig":
        # Each run ends at the rule's far end; the next would start there with a tracking error of ~66 deg,
        # and a stopped run must not be followed by one that re-enables the drives by itself.
        raise RigError("compare runs the five back to back on the simulated rig only; on the real rig run "
                       "each controller with `rig run --backend rig --controller NAME`, returning the arm to "
                       "the start point in between")
    cfg = load_config(args.config)
    results = {}
    folders = {}
    stopped = {}
    for name in CONTROLLERS:
        bar = ProgressBar(name)
        result = run_experiment(cfg, controller=name, backend=args.backend, out=args.out, seed=args.seed,
                                duration=args.duration, progress=bar)
        results[name] = result.metrics
        if not result.stop.ok:
            bar.finish()
        print(f"{name}: {result.folder} ({result.stop.line()})")
        folders[name] = Path(result.folder)
        if not result.stop.ok:  # an operator's stop or a trip ends the comparison, it does not skip ahead
            stopped[name] = result.stop
            break
    print()
    print("Table 4 (L2 over the joint-space error, see README):")
    paper = args.config is None or is_paper_task(cfg)  # the default config's task is the paper's
    print(format_table(results, paper=paper, stopped=stopped))
    if stopped:  # its stop line is above, beside its folder
        print(f"rig compare: {next(iter(stopped))} did not complete; the remaining controllers were not run",
              file=sys.stderr)
        return 1
    if args.plot:
        from rig.experiment.plots import plot_compare
        from rig.runlog import RunFolder

        where = RunFolder.create(args.out, "compare").path  # a new folder, never one of the runs'
        print()
        for path in plot_compare(folders, where, args.fig_format, args.dpi):
            print(f"figure: {path}")
    return 0

"""rig plot RUN_DIR: Figures 9-12 of the paper from a run folder, as PNG, PDF or SVG."""

from __future__ import annotations

import argparse

from .run import add_figure_options


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", help="a run folder written by rig run")
    add_figure_options(p)


def run(args: argparse.Namespace) -> int:
    from rig.experiment.plots import plot_run

    for path in plot_run(args.run_dir, args.fig_format, args.dpi):
        print(f"figure: {path}")
    return 0

"""rig twin: a recorded run again on the simulated rig with the identified plant, Table 4 side by side."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import args as types


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=types.path, metavar="RUN_DIR", help="the recorded run (real or simulated rig)")
    p.add_argument("--identified", type=types.path, metavar="FILE",
                   help="rig identify's identified.yaml, or its folder (default: RUN_DIR/identified.yaml)")
    p.add_argument("--out", type=types.path, default="runs", help="folder for the twin's run folder (runs/)")
    p.add_argument("--as-nominal", action="store_true",
                   help="a simulated run only: the identified arm as the controllers' nominal model instead, "
                        "the run's simulated plant kept")
    p.add_argument("--no-plot", action="store_true", help="skip twin.png (no matplotlib needed)")


def run(args: argparse.Namespace) -> int:
    from rig.experiment.progress import ProgressBar
    from rig.identify.twin import format_rows, plot, run_twin

    identified = args.identified or str(Path(args.run) / "identified.yaml")
    bar = ProgressBar("twin")
    twin = run_twin(args.run, identified, out=args.out, progress=bar, as_nominal=args.as_nominal)
    if not twin.ok:
        bar.finish()
    print(f"twin run folder: {twin.twin}")
    print(format_rows(twin))
    if not args.no_plot:
        print(f"figure: {plot(twin)}")
    if not twin.ok:
        print(f"rig twin: the twin stopped: {twin.stop_line}", file=sys.stderr)
        return 1
    return 0

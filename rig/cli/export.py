"""rig export: a run folder's samples.csv and samples.mat from its binary record (e.g. a killed run),
or with --mcap the whole run as one MCAP file for Foxglove and MCAP readers."""

from __future__ import annotations

import argparse
from pathlib import Path

from rig.errors import RigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (it holds samples.bin)")
    p.add_argument("--mcap", metavar="FILE",
                   help="instead, write the run as an MCAP file for Foxglove: joint states, frames and scene "
                        "in Foxglove's schemas, the URDF, the loop's numbers, the raw CAN frames of bus.log, "
                        "the stop; log times are the run's t (docs/foxglove.md; the monitor extra)")


def run(args: argparse.Namespace) -> int:
    if args.mcap:
        return _mcap(args)
    from rig.runlog.export import RECORD, export_run
    from rig.runlog.record import RecordError

    folder = Path(args.run_dir)
    if not (folder / RECORD).is_file():
        raise RigError(f"{folder} is not a run folder: {RECORD} is missing")
    try:
        csv_path, mat_path, rows = export_run(folder)
    except RecordError as exc:
        raise RigError(str(exc)) from None
    except OSError as exc:
        raise RigError(f"{folder}: cannot write the samples: {exc.strerror or exc}") from None
    print(f"{rows} cycles: {csv_path}, {mat_path}")
    return 0


def _mcap(args: argparse.Namespace) -> int:
    try:
        from rig.export.mcap import write_mcap
    except ImportError as exc:
        raise RigError(f"--mcap needs the monitor extra (pip install -e '.[monitor]'): {exc}") from None
    from rig.runlog.record import RecordError

    try:
        print(write_mcap(args.run_dir, args.mcap).line())
    except RecordError as exc:
        raise RigError(str(exc)) from None
    return 0

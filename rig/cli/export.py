"""rig export: a run folder's samples.csv and samples.mat from its binary record (e.g. a killed run)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rig.errors import RigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (it holds samples.bin)")


def run(args: argparse.Namespace) -> int:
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

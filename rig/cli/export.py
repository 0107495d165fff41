"""rig export: a run folder in other formats (--mcap: one MCAP file for Foxglove and MCAP readers)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="the run folder")
    p.add_argument("--mcap", metavar="FILE",
                   help="write the run as an MCAP file: samples on named topics, the raw CAN frames of "
                        "bus.log, the supervisor's stop as a foxglove.Log")


def run(args: argparse.Namespace) -> int:
    from rig.errors import RigError

    if not args.mcap:
        raise RigError("nothing to export: name a format, e.g. --mcap FILE")
    try:
        from rig.export.mcap import write_mcap
    except ImportError as exc:
        raise RigError(f"--mcap needs the monitor extra (pip install -e '.[monitor]'): {exc}") from None
    print(write_mcap(args.run_dir, args.mcap).line())
    return 0

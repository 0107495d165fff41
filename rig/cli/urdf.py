"""rig urdf: the configured arm as a URDF (links, joints and limits, masses, inertias, the sensor frame,
the rule), for Foxglove's 3D panel or any URDF tool; every run folder holds the same file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import args as types


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("-o", "--output", type=types.path, metavar="FILE", help="write it here (default: stdout)")


def run(args: argparse.Namespace) -> int:
    from rig.errors import RigError
    from rig.export.urdf import urdf_xml
    from rig.loading import load_config

    text = urdf_xml(load_config(args.config))
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.output).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise RigError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    print(f"urdf: {args.output}")
    return 0

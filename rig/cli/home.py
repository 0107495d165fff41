"""rig home: zero the encoders with the arm held still at a known pose; writes homing.zero_file."""

from __future__ import annotations

import argparse

from . import args as types


def _angles_deg(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected Q1,Q2,Q3 in degrees, got {text!r}") from None
    if not all(abs(v) <= 360.0 for v in values):
        raise argparse.ArgumentTypeError(f"angles in degrees within +-360, got {text!r}")
    return values


def add_arguments(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--at", choices=("start", "end"),
                       help="the arm is at the trajectory's start (or end) mark on the rule")
    where.add_argument("--at-deg", type=_angles_deg, metavar="Q1,Q2,Q3",
                       help="the arm is held at these joint angles (a jig), degrees")
    types.add_rig_target(p)
    p.epilog = ("The drives stay disabled with their brakes on throughout. The counts must stay steady for "
                "homing.still_window_s; the offsets and the drives' boot counts go to homing.zero_file, "
                "which every later run checks.")


def run(args: argparse.Namespace) -> int:
    from rig.homing.home import home
    from rig.loading import load_config

    cfg = load_config(args.config)
    done = home(cfg, args.at if args.at is not None else args.at_deg, backend=args.backend, seed=args.seed)
    offsets = ", ".join(f"{name} {v:+.4f}" for name, v in done.zero.offsets_deg.items())
    boots = ", ".join(f"{name} {b}" for name, b in done.zero.boots.items())
    print(f"homed at {done.zero.at}: zero offsets (deg) {offsets}; tip {done.off_rule_m * 1e3:.3f} mm off "
          f"the rule; boot {boots}")
    print(f"zero file: {done.path}")
    return 0

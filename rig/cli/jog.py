"""rig jog: the tip along the rule by the keys (a Textual screen), or --to a mark; speed-limited, the
supervisor active, braked at the end."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from . import args as types

if TYPE_CHECKING:
    from rig.config import RigConfig


def _mark(text: str) -> str | float:
    if text in ("start", "end"):
        return text
    try:
        return float(text) / 1000.0  # mm at the edge, m inside
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected start, end or mm along the rule, got {text!r}") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--to", type=_mark, metavar="start|end|X_MM",
                   help="where the tip goes: the trajectory's start or end mark, or mm along the rule from "
                        "the start toward the end (without it: by the keys, on a screen)")
    types.add_rig_target(p)
    p.epilog = ("By the keys: hold → or l to move toward the end mark, ← or h toward the start (at most "
                "0.2 s of motion after the last key repeat), e e-stops, q quits; the screen shows q, the "
                "tip along the rule and the wrench (needs the monitor extra: Textual). "
                "With --to: the motion is the return to the start's: a quintic along the rule within "
                "approach.max_velocity and max_acceleration, under the nominal controller with the "
                "supervisor active, then a hold until settled; the drives end disabled with their brakes "
                "on. Emergency stop: kill -USR1 <pid>, or e and Enter.")


def run(args: argparse.Namespace) -> int:
    from rig.experiment.jog import jog
    from rig.loading import load_config

    cfg = load_config(args.config)
    if args.to is None:
        return _by_keys(cfg, args)
    done = jog(cfg, args.to, backend=args.backend, seed=args.seed)
    if not done.moved:
        print(f"the tip is at {done.before_m * 1e3:.1f} mm along the rule already")
    else:
        print(f"the tip moved from {done.before_m * 1e3:.1f} to {done.after_m * 1e3:.1f} mm along the rule "
              f"({done.cycles} cycles); drives disabled, brakes on")
    return 0


def _by_keys(cfg: RigConfig, args: argparse.Namespace) -> int:
    from rig.errors import RigError

    try:
        from rig.monitor.jog import JogApp
    except ImportError as exc:
        raise RigError(f"rig jog by the keys needs the monitor extra (pip install -e '.[monitor]'), or use "
                       f"--to: {exc}") from None
    from rig.experiment.jog import KeyJog

    with KeyJog(cfg, backend=args.backend, seed=args.seed) as keys:
        JogApp(keys).run()
    if keys.trip is not None:
        print(f"rig jog: {keys.trip.line()}; drives disabled, brakes on")
        return 1
    print("rig jog: drives disabled, brakes on")
    return 0

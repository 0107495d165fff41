"""rig jog --to: the tip to a mark on the rule, speed-limited, the supervisor active, braked at the end."""

from __future__ import annotations

import argparse

from . import args as types


def _mark(text: str) -> str | float:
    if text in ("start", "end"):
        return text
    try:
        return float(text) / 1000.0  # mm at the edge, m inside
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected start, end or mm along the rule, got {text!r}") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--to", type=_mark, required=True, metavar="start|end|X_MM",
                   help="where the tip goes: the trajectory's start or end mark, or mm along the rule from "
                        "the start toward the end")
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--backend", choices=("sim", "rig"), default="rig",
                   help="rig: the configured bus (default); sim: a simulated rig in this process")
    p.add_argument("--seed", type=types.seed,
                   help="seed of the simulated rig's noise (default: the config's)")
    p.epilog = ("The motion is the return to the start's: a quintic along the rule within "
                "approach.max_velocity and max_acceleration, under the nominal controller with the "
                "supervisor active, then a hold until settled; the drives end disabled with their brakes "
                "on. Emergency stop: kill -USR1 <pid>, or e and Enter.")


def run(args: argparse.Namespace) -> int:
    from rig.experiment.jog import jog
    from rig.loading import load_config

    cfg = load_config(args.config)
    done = jog(cfg, args.to, backend=args.backend, seed=args.seed)
    if not done.moved:
        print(f"the tip is at {done.before_m * 1e3:.1f} mm along the rule already")
    else:
        print(f"the tip moved from {done.before_m * 1e3:.1f} to {done.after_m * 1e3:.1f} mm along the rule "
              f"({done.cycles} cycles); drives disabled, brakes on")
    return 0

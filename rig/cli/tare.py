"""rig tare: zero the force sensor with the tip free of load; writes the bias into sensor.calibration."""

from __future__ import annotations

import argparse

from . import args as types


def add_arguments(p: argparse.ArgumentParser) -> None:
    types.add_rig_target(p)
    p.add_argument("--samples", type=types.positive_int, default=500,
                   help="DAQ samples to average (default 500: 0.5 s at 1 kHz)")
    p.add_argument("--out", type=types.path,
                   help="the calibration file to write (default: the one sensor.calibration names; the "
                        "nominal matrix when it names none)")


def run(args: argparse.Namespace) -> int:
    from rig.calibration.tare import tare
    from rig.loading import load_config
    from rig.sensor.equations import WRENCH_AXES

    cfg = load_config(args.config)
    done = tare(cfg, samples=args.samples, out=args.out, backend=args.backend, seed=args.seed)
    before = ", ".join(f"{a} {v:+.4f}" for a, v in zip(WRENCH_AXES, done.before, strict=True))
    print(f"tared over {done.samples} samples: the wrench at rest was {before} (N, N·m); now zero")
    print(f"calibration file: {done.path}")
    return 0

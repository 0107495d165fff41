"""rig excite: design an excitation (a Fourier series per joint) and run it in free space as a run folder."""

from __future__ import annotations

import argparse
import math
import sys

from . import args as types


def pose_deg(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: joint angles in deg, comma-separated") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: the angles must be finite")
    return values


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml); its "
                   "task.constraint is taken off for the run (free space)")
    p.add_argument("--backend", choices=("sim", "rig"), default="sim",
                   help="sim: the simulated rig over python-can virtual, lockstep; rig: the configured bus")
    p.add_argument("--out", type=types.path, default="runs", help="folder for run folders (default runs/)")
    p.add_argument("--seed", type=types.seed,
                   help="seed of the simulated rig's noise (default: the config's)")
    p.add_argument("--pose-deg", type=pose_deg, default=[0.0, 45.0, -45.0], metavar="Q1,Q2,Q3",
                   help="the rest pose every period starts and ends at, deg (default 0,45,-45)")
    p.add_argument("--period", type=types.positive_float, default=10.0, help="s, the series' period (10)")
    p.add_argument("--harmonics", type=types.positive_int, default=4, help="per joint (4)")
    p.add_argument("--periods", type=types.positive_int, default=3,
                   help="periods run (3; rig identify skips the first)")
    p.add_argument("--approach", type=types.positive_float, default=3.0,
                   help="s to move from the current pose to the rest pose (3)")
    p.add_argument("--design-seed", type=types.seed, default=0, help="seed of the optimiser's starts (0)")
    p.add_argument("--excitation", type=types.path, metavar="FILE",
                   help="run this excitation.yaml (a run folder's, or --design-only's) instead of designing")
    p.add_argument("--design-only", type=types.path, metavar="FILE",
                   help="design, write the excitation to FILE and stop (nothing moves)")
    p.epilog = ("The run is an ordinary one under joint-space computed torque (nominal model) plus PD with "
                "the supervisor active: e-stop with kill -USR1 <pid> or e and Enter; a trip, Ctrl-C or "
                "SIGTERM stop the rig in the safe state and exit 1.")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np  # here, not at the top: `rig excite --help` needs no numpy

    from rig.config import ConfigError
    from rig.experiment.progress import ProgressBar
    from rig.identify.excite import design_for, read_excitation, run_excitation, write_excitation
    from rig.loading import load_config

    cfg = load_config(args.config)
    if args.excitation and args.design_only:
        raise ConfigError("--excitation and --design-only: one or the other")
    record: dict = {}
    if args.excitation:
        exc, _ = read_excitation(Path(args.excitation))
        if exc.q0.size != cfg.n_joints:
            raise ConfigError(f"{args.excitation}: {exc.q0.size} joints, the config has {cfg.n_joints}")
    else:
        if len(args.pose_deg) != cfg.n_joints:
            raise ConfigError(f"--pose-deg: {cfg.n_joints} angles expected, got {len(args.pose_deg)}")
        design = design_for(cfg, np.radians(args.pose_deg), period=args.period, harmonics=args.harmonics,
                            seed=args.design_seed)
        exc = design.excitation
        record = {"condition_number": float(design.condition), "peaks": design.peak}
        print(f"excitation: condition number {design.condition:.1f}; peaks per joint: "
              + "; ".join(f"{k} {np.round(v, 3).tolist()}" for k, v in design.peak.items()))
        if args.design_only:
            write_excitation(Path(args.design_only), exc, **record)
            print(f"excitation: {args.design_only}")
            return 0
    bar = ProgressBar("excite")
    result = run_excitation(cfg, exc, periods=args.periods, approach=args.approach, backend=args.backend,
                            out=args.out, seed=args.seed, progress=bar, record=record)
    if not result.stop.ok:
        bar.finish()
    print(f"run folder: {result.folder}")
    if not result.stop.ok:
        print(f"rig excite: stopped: {result.stop.line()}", file=sys.stderr)
        return 1
    return 0

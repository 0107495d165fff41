"""rig identify: the arm's dynamics from run folders (rig excite's, or any), as identified.yaml and a PNG."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from . import args as types


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("runs", nargs="+", type=types.path, metavar="RUN_DIR",
                   help="run folders to identify from (one rig: the same link lengths and rate)")
    p.add_argument("--validate", type=types.path, metavar="RUN_DIR",
                   help="a run not used in the fit: the report PNG and the RMS error are on it")
    p.add_argument("--out", type=types.path,
                   help="folder for identified.yaml and identify.png (default: the first RUN_DIR)")
    p.add_argument("--cutoff-hz", type=types.positive_float,
                   help="low-pass of q, tau and the regressor (default: 5x an excitation's top harmonic; "
                        "15 Hz for other runs)")
    p.add_argument("--skip-periods", type=types.positive_int, default=None,
                   help="an excitation's first periods left out (default 1: the approach's transient)")
    p.add_argument("--same-torque-constants", action="store_true",
                   help="do not fit joints 2..n's torque constants relative to joint 1's (fewer parameters; "
                        "right when the drives are known to match)")
    p.add_argument("--no-plot", action="store_true", help="skip the report PNG (no matplotlib needed)")


def run(args: argparse.Namespace) -> int:
    from rig.identify.output import write
    from rig.identify.pipeline import Options, identify, validate

    started = time.perf_counter()
    defaults = Options()
    options = Options(
        harmonic_cutoff_hz=args.cutoff_hz,
        filter_cutoff_hz=args.cutoff_hz or defaults.filter_cutoff_hz,
        skip_periods=defaults.skip_periods if args.skip_periods is None else args.skip_periods,
        ratios=not args.same_torque_constants,
    )
    result = identify(args.runs, options)
    validation = validate(result, args.validate) if args.validate else None
    out = Path(args.out or args.runs[0])
    out.mkdir(parents=True, exist_ok=True)
    path = write(result, validation, out)
    print(table(result))
    fit = result.fit
    print(f"condition number {fit.condition:.1f}; {fit.rows} independent equations; residual std "
          + ", ".join(f"{s:.2e}" for s in fit.sigma) + " N·m")
    cons = result.consistent
    if cons.projected:
        print("consistency: no physical arm reproduces the estimate; moved to the nearest one")
    beyond = [n for n, m in zip(result.base.names, cons.moved, strict=True) if abs(m) > 1.0]
    if beyond:
        print("consistency moved beyond one standard deviation: " + ", ".join(
            f"{n} ({m:+.1f} σ)" for n, m in zip(result.base.names, cons.moved, strict=True) if n in beyond))
    if validation is not None:
        print(f"validation on {validation.folder}: RMS error " + ", ".join(
            f"{100 * r:.2f} %" for r in validation.relative) + " of the RMS torque")
    print(f"identified: {path}")
    if not args.no_plot:
        from rig.identify.report import plot

        print(f"report: {plot(result, validation, out)}")
    print(f"({time.perf_counter() - started:.1f} s)")
    return 0


def table(result) -> str:
    import numpy as np  # here, not at the top: `rig identify --help` needs no numpy

    fit, base = result.fit, result.base
    units = dict(zip(base.names, base.units, strict=True))
    lines = [f"{'':<5} {'identified':>12} {'std':>10} {'consistent':>12} {'nominal':>10}  unit"]
    for i, name in enumerate(fit.names):
        est, std = fit.estimate[i], fit.std[i]
        if i < base.size:
            cons, nom, unit = result.consistent.parameters[i], result.nominal_parameters[i], units[name]
        else:
            cons, nom, unit = np.nan, 1.0, "of joint 1's"
        lines.append(f"{name:<5} {est:>12.5g} {std:>10.2g} {cons:>12.5g} {nom:>10.5g}  {unit}")
    return "\n".join(lines)

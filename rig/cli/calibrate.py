"""rig calibrate: the force/moment sensor's 6x6 matrix and bias from a load plan, with its figures.

Measured mode (the default) tares the sensor and walks the operator through the plan on the rig (or on
the simulated rig, whose fixture is then the operator), saving a recording; scripted mode (--recording)
fits a recording again offline. Either way the plan is checked before anything is measured, and a fit
unfit to use is refused rather than written.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from . import args as types

if TYPE_CHECKING:  # the calibration stack pulls in scipy.stats: import it only when calibrating
    from rig.calibration.session import Prompt, Reader
    from rig.config import RigConfig


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plan", type=types.path, required=True,
                   help="load plan YAML (e.g. configs/loadplans/uarm-basic.yaml)")
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--backend", choices=("sim", "rig"), default="rig",
                   help="rig: the configured bus, the operator at the terminal; sim: the simulated rig, its "
                        "fixture applying each load (default rig)")
    p.add_argument("--recording", type=types.path,
                   help="fit this recording offline instead of measuring (scripted mode)")
    p.add_argument("--out", type=types.path,
                   help="calibration YAML to write (default calibrations/<sensor id>-<time>.yaml)")
    p.add_argument("--record", type=types.path,
                   help="where a measured session saves its recording (default: beside --out)")
    p.add_argument("--sensor-id", help="written into the file (default: <config name>-ft<node id>)")
    p.add_argument("--kfold", type=types.positive_int, default=5,
                   help="folds when no step is marked validation (default 5)")
    p.add_argument("--no-plot", action="store_true", help="skip the residual PNG")
    p.add_argument("--seed", type=types.seed, help="seed of the simulated rig (default: the config's)")
    g = p.add_argument_group("capture overrides (default: the plan's capture section)")
    g.add_argument("--samples", type=types.positive_int, help="samples per step")
    g.add_argument("--tare-samples", type=types.positive_int, help="samples of the tare")
    g.add_argument("--steady-threshold", type=types.positive_float,
                   help="N per channel: std and drift of a steady reading")
    g.add_argument("--settle-timeout", type=types.positive_float,
                   help="s of rig time to wait for a steady reading")


@contextlib.contextmanager
def _measuring(cfg: RigConfig, backend: str, seed: int) -> Iterator[tuple[Reader, Prompt]]:
    """(reader, operator) for the chosen backend; the sim's composition point lives here."""
    from rig.calibration.live import live_reader
    from rig.calibration.session import stdin_prompt

    if backend == "rig":
        with live_reader(cfg) as read:
            yield read, stdin_prompt
        return
    from rig.clock import LockstepClock
    from sim_backend.attach.inproc import inproc_sim
    from sim_backend.fixture import Fixture

    with inproc_sim(cfg, seed=seed) as sim:
        fixture = Fixture(sim, echo=print)
        try:
            with live_reader(sim.host_config(cfg), clock=LockstepClock(cfg.timing)) as read:
                yield read, fixture.operator()
        finally:
            fixture.close()


def calibrate(args: argparse.Namespace, prompt: Prompt | None = None) -> Path:
    """The whole command; `prompt` replaces the operator (stdin, or the sim's fixture) when given."""
    from rig.calibration.analysis import analyse
    from rig.calibration.checks import check_design, check_ranges
    from rig.calibration.errors import CalibrateError
    from rig.calibration.output import calibration_document, write_calibration
    from rig.calibration.plan import load_plan
    from rig.calibration.record import file_record
    from rig.calibration.recording import read_recording
    from rig.calibration.report import format_report
    from rig.calibration.session import Session
    from rig.errors import RigError
    from rig.experiment.progress import ProgressBar
    from rig.loading import load_config

    cfg = load_config(args.config)
    plan = load_plan(args.plan).with_capture(
        samples=args.samples, tare_samples=args.tare_samples, steady_threshold=args.steady_threshold,
        settle_timeout_s=args.settle_timeout)
    check_ranges(plan, cfg.sensor)  # before anything is measured
    cond = check_design(plan, cfg.sensor)
    sensor_id = args.sensor_id or f"{cfg.name}-ft{cfg.sensor.node_id}"
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or f"calibrations/{sensor_id}-{stamp}.yaml")
    print(f"plan {plan.name!r}: {len(plan.steps)} steps ({len(plan.validation_steps)} for validation), "
          f"design condition number {cond:.3g}")
    if args.recording:
        recording = Path(args.recording)
    else:
        recording = Path(args.record or out.with_suffix(".recording.csv"))
        recording.parent.mkdir(parents=True, exist_ok=True)
        seed = cfg.seed if args.seed is None else args.seed
        with _measuring(cfg, args.backend, seed) as (read, default_prompt):
            session = Session(plan, cfg.sensor, read, prompt or default_prompt, cfg.timing.rate_hz,
                              progress=lambda label: ProgressBar(label))
            session.run(recording)
        print(f"recording: {recording}")
    try:
        result = analyse(plan, cfg.sensor, read_recording(recording), k=args.kfold)
    except CalibrateError as exc:
        if args.recording:
            raise
        raise type(exc)(f"{exc} (no calibration written; the recording is kept: {recording})") from None
    print(format_report(result))
    path = write_calibration(out, calibration_document(result, plan, cfg.sensor, sensor_id))
    print(f"calibration: {path} (sha256 {file_record(path)['sha256'][:16]}...); "
          f"use it with sensor.calibration: {path}")
    if not args.no_plot:
        from rig.calibration.plot import plot_residuals

        try:
            print(f"figure: {plot_residuals(result, out.with_suffix('.residuals.png'))}")
        except RigError as exc:
            print(f"no figure: {exc}", file=sys.stderr)
    return path


def run(args: argparse.Namespace) -> int:
    calibrate(args)
    return 0

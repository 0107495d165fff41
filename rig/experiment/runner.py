"""One run of the Section 7 experiment: the same loop on the simulated rig and on the real one.

Only the bus and the clock differ between backends: `sim` attaches the simulated rig to python-can
`virtual` in this process and runs in lockstep (as fast as the machine allows, bit-for-bit repeatable);
`rig` opens the configured bus and paces the loop by the wall clock.
"""

from __future__ import annotations

import contextlib
import math
import signal
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from rig.calibration.record import file_record
from rig.config import RigConfig
from rig.errors import RigError
from rig.runlog import RunFolder, StopReason
from rig.safety import SafetyTrip, Supervisor
from rig.safety.operator import operator_estop
from rig.safety.signals import SignalGuard

from .columns import sample_columns
from .trace import BusTrace

Backend = Literal["sim", "rig"]
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class RunResult:
    folder: Path
    controller: str
    stop: StopReason
    metrics: dict
    cycles: int


class Terminated(Exception):
    """SIGTERM, turned into an exception so the loop unwinds through the safe state."""


@contextlib.contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    def handler(signum: int, frame: object) -> None:
        raise Terminated("terminated by SIGTERM")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def resolve(cfg: RigConfig, controller: str | None, seed: int | None) -> RigConfig:
    """The config as it will run: the controller and seed chosen on the command line written in."""
    control = cfg.control.model_copy(update={"controller": controller or cfg.control.controller})
    return cfg.model_copy(update={"control": control, "seed": cfg.seed if seed is None else seed})


def run_experiment(
    cfg: RigConfig,
    *,
    controller: str | None = None,
    backend: Backend = "sim",
    out: str | Path = "runs",
    exact_out: bool = False,
    seed: int | None = None,
    duration: float | None = None,
    progress: Progress | None = None,
) -> RunResult:
    """Run one controller through the experiment and leave a complete run folder behind."""
    if cfg.faults and backend != "sim":
        from rig.config import ConfigError

        raise ConfigError(f"faults: {len(cfg.faults)} configured, but faults are injected into the "
                          "simulated rig only (backend sim)")
    if any(f.kind == "corrupt" for f in cfg.faults):  # the embedded sim is on python-can virtual
        from rig.config import ConfigError

        raise ConfigError("faults: corrupt flips bytes of the serial link: use rig sim-serve --attach serial "
                          "and a bus.kind serial config, not the embedded simulated rig")
    cfg = resolve(cfg, controller, seed)
    name = cfg.control.controller
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise RigError(f"duration must be a positive number of seconds, got {duration}")
    try:
        folder = RunFolder.create(out, name, exact=exact_out)
    except OSError as exc:
        raise RigError(f"cannot create a run folder under {out}: {exc.strerror or exc}") from None
    folder.write_meta(cfg, controller=name, backend=backend, seed=cfg.seed,
                      calibration=file_record(cfg.sensor.calibration))  # the path and its sha256
    _write_catalogue(cfg, folder)
    total = duration if duration is not None else cfg.task.trajectory.duration
    n_cycles = int(round(total * cfg.timing.rate_hz)) + 1
    loop = _Loop(cfg, folder, backend, n_cycles, progress)
    try:
        with _sigterm_unwinds():
            stop = loop.run()
    finally:
        loop.close()
    metrics = loop.metrics()
    folder.write_metrics(metrics)
    folder.write_stop(stop)
    return RunResult(folder.path, name, stop, metrics, loop.completed)


def _write_catalogue(cfg: RigConfig, folder: RunFolder) -> None:
    """The catalogue expanded to this rig's node ids, so `cantools decode catalogue.dbc < bus.log` works."""
    from firmware_protocol.expand import expanded_dbc

    nodes = {"HOST": [0], "JOINT": [j.node_id for j in cfg.joints], "DAQ": [cfg.sensor.node_id]}
    folder.file(RunFolder.CATALOGUE).write_text(expanded_dbc(nodes), encoding="utf-8")


class _Loop:
    """The cycle: read state, estimate q-dot, run the controller, write torques, log the row."""

    def __init__(self, cfg: RigConfig, folder: RunFolder, backend: Backend, n_cycles: int,
                 progress: Progress | None) -> None:
        self.cfg = cfg
        self.folder = folder
        self.backend = backend
        self.n_cycles = n_cycles
        self.progress = progress
        self.completed = 0
        self.clamps: list[int] = []
        self._nan = [math.nan] * max(cfg.n_joints, 2)
        self.writer = folder.samples(sample_columns(cfg.n_joints))

    def run(self) -> StopReason:
        from rig.clock import LockstepClock, WallClock
        from rig.control import make_controller
        from rig.estimation import make_estimator
        from rig.hal import Rig
        from rig.transport import open_transport

        cfg = self.cfg
        n = cfg.n_joints
        cycle_no: int | None = None
        t_now: float | None = None
        try:
            with contextlib.ExitStack() as stack:
                guard = SignalGuard()  # released last on the way out ...
                stack.callback(guard.release)
                # The host joins the bus first, so the simulated nodes' boot heartbeats reach it: configure
                # needs no wall-clock heartbeat, and every frame of a lockstep run comes in code order.
                transport = stack.enter_context(open_transport(cfg))
                trace = stack.enter_context(BusTrace(self.folder.file(RunFolder.TRACE)))
                transport.tap = trace
                sim = None
                if self.backend == "sim":
                    from sim_backend.attach.virtual import virtual_sim  # the composition point

                    sim = stack.enter_context(virtual_sim(cfg, seed=cfg.seed))
                clock = LockstepClock(cfg.timing) if sim is not None else WallClock(cfg.timing)
                rig = stack.enter_context(Rig(cfg, transport, clock=clock))
                supervisor = Supervisor(cfg)
                self.clamps = supervisor.clamps  # per joint, counted as the run goes
                stack.enter_context(operator_estop(supervisor.request_estop))
                stack.callback(guard.hold)  # ... held first: no signal cuts the safe stop short
                controller = make_controller(cfg)
                estimator = make_estimator(cfg)
                rig.configure()
                rig.activate()
                t_prev = None
                overruns = 0
                zero = np.zeros(n)
                for k in range(self.n_cycles):
                    cycle_no = k
                    state = rig.cycle()
                    # CPU time of this thread: estimation, supervisor, controller, encode (and, in lockstep,
                    # the simulated drives' handling of the torque frame, which runs inside write()).
                    start = time.thread_time()
                    t_now = state.t
                    overran = state.overruns > overruns
                    overruns = state.overruns
                    if all(map(math.isfinite, state.q.tolist() + state.wrench.tolist())):
                        if t_prev is None:
                            estimator.reset(state.q, state.t)
                            dq = zero
                        else:
                            dq = estimator.update(state.q, state.t)
                        dt = cfg.timing.period if t_prev is None else state.t - t_prev
                        t_prev = state.t
                        trip = supervisor.check_state(state, dq)
                        if trip is not None:  # a state that trips never reaches the controller
                            raise SafetyTrip(trip)
                        out = controller.update(state.t, state.q, dq, state.wrench, dt)
                        trip = supervisor.check_command(state, out.tau, out.qd)
                        if trip is not None:  # nothing of it is sent; stop.json holds the cycle
                            raise SafetyTrip(trip)
                        tau = supervisor.tau  # clamped to safety.torque_limits
                    else:
                        # No encoder or DAQ reading yet (a frame missing since activation): nothing to
                        # estimate or control. The frame checks count the misses and trip at
                        # safety.missing_cycles.
                        trip = supervisor.check_state(state)
                        if trip is not None:
                            raise SafetyTrip(trip)
                        dq = out = None
                        tau = zero
                    rig.write(tau)
                    compute_us = (time.thread_time() - start) * 1e6
                    self._write_row(k, state, dq, out, tau, sim, compute_us, overran)
                    self.completed = k + 1
                    if self.progress is not None:
                        self.progress(k + 1, self.n_cycles)
            return StopReason(True, "completed", cycle=self.completed, t=t_now)
        except SafetyTrip as exc:
            return exc.trip.stop_reason()
        except KeyboardInterrupt:
            return StopReason(False, "interrupted by the operator (SIGINT)", cycle=cycle_no, t=t_now,
                              check="sigint")
        except Terminated as exc:
            return StopReason(False, str(exc), cycle=cycle_no, t=t_now, check="sigterm")
        except RigError as exc:
            return StopReason(False, str(exc), cycle=cycle_no, t=t_now)
        except Exception as exc:  # a bug: the rig is already in its safe state; say so in one line
            path = self.folder.file("traceback.txt")
            path.write_text(traceback.format_exc(), encoding="utf-8")
            return StopReason(False, f"{type(exc).__name__}: {exc} (traceback in {path})", cycle=cycle_no,
                              t=t_now, check="exception")

    def _write_row(self, k: int, state, dq, out, tau, sim, compute_us: float, overran: bool) -> None:
        """One line of samples.csv (columns.py); NaN where the cycle had no estimate or controller output."""
        n = self.cfg.n_joints
        nan = self._nan
        if sim is not None:
            with sim.lock:
                truth = sim.plant.state
            tau_d, q_true, dq_true = truth.tau_d, truth.q, truth.dq
        else:
            tau_d = q_true = dq_true = nan[:n]
        if out is None:
            dq = nan[:n]
            qd = dqd = nan[:n]
            x1 = x2 = theta = math.nan
            lam = lambda_c = nan[:2]
        else:
            qd, dqd, x1, x2, theta, lam, lambda_c = (out.qd, out.dqd, out.x1, out.x2, out.theta_norm, out.lam,
                                                     out.lambda_c)
        self.writer.write([  # arrays whole: the writer takes each by tolist() (cheaper than * here)
            k, state.t, state.q, dq, qd, dqd, x1, x2, tau, tau_d, q_true, dq_true, lam, lambda_c,
            state.wrench, float(state.wrench_valid), theta, compute_us,
            float(len(state.missing)), float(len(state.stale)), float(overran),
        ])

    def close(self) -> None:
        self.writer.close()

    def metrics(self) -> dict:
        from rig.model.indices import performance_indices
        from rig.runlog import read_samples

        path = self.folder.file(RunFolder.SAMPLES)
        cols = read_samples(path)
        rows = len(cols["t"])
        if rows:
            self.folder.write_mat()
        n = self.cfg.n_joints
        stack = lambda prefix: np.column_stack([cols[f"{prefix}{i}"] for i in range(1, n + 1)])  # noqa: E731
        # The indices cover the cycles the controller ran (none before the first encoder reading).
        # E[λ] of Table 4 is over λ = [Fx, Mz] as the sensor measures them (Section 7.1).
        q, qd, tau = stack("q"), stack("qd"), stack("tau")
        lam = np.column_stack([cols["Fx"], cols["Mz"]])
        ran = np.isfinite(q).all(axis=1) & np.isfinite(qd).all(axis=1)
        if ran.sum() < 2:
            return {"cycles": rows}
        indices = performance_indices(cols["t"][ran], q[ran], qd[ran], tau[ran], lam[ran])
        return {"cycles": rows, **indices,
                "compute_us_median": float(np.median(cols["compute_us"])),
                "compute_us_p90": float(np.percentile(cols["compute_us"], 90)),
                "missing_frames": int(np.sum(cols["missing"])), "stale_frames": int(np.sum(cols["stale"])),
                "overruns": int(np.sum(cols["overrun"])),
                "torque_clamps": int(sum(self.clamps))}

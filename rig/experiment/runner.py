"""One run of the Section 7 experiment: the same loop on the simulated rig and on the real one.

Only the bus and the clock differ between backends (rig.experiment.backend): `sim` puts the simulated
rig on an in-process python-can channel and runs in lockstep (as fast as the machine allows,
bit-for-bit repeatable); `rig` opens the configured bus and paces the loop by the wall clock.

Each cycle: the HAL's state, Cycle.values (estimate, supervise, control), the torque frame, one row
stored in samples.bin (a shared mapping of the file) and the cycle's bus frames committed to bus.log
(one write(2)), so a SIGKILL loses no completed cycle. samples.csv, samples.mat and metrics.json are
made from the record's rows in memory when the run ends (`rig export` makes the first two for a run
that was killed).
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig.calibration.record import file_record
from rig.config import ConfigError, RigConfig
from rig.errors import BusLost, RigError, Terminated
from rig.export.urdf import write_urdf
from rig.runlog import RunFolder, StopReason
from rig.runlog.export import RECORD, write_csv, write_mat
from rig.runlog.record import RecordError, RecordWriter
from rig.runlog.space import claim
from rig.safety import SafetyTrip, Supervisor
from rig.safety.operator import operator_estop
from rig.safety.signals import RunStack, run_signals
from rig.safety.stops import bus_lost

from . import row as rowmod
from .backend import BackendKind, open_backend, sim_core
from .cycle import Cycle
from .metrics import run_metrics
from .trace import BusTrace

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class RunResult:
    folder: Path
    controller: str
    stop: StopReason
    metrics: dict
    cycles: int


def resolve(cfg: RigConfig, controller: str | None, seed: int | None) -> RigConfig:
    """The config as it will run: the controller and seed chosen on the command line written in."""
    control = cfg.control.model_copy(update={"controller": controller or cfg.control.controller})
    return cfg.model_copy(update={"control": control, "seed": cfg.seed if seed is None else seed})


def _refuse(cfg: RigConfig, backend: BackendKind, duration: float | None, pace: bool) -> None:
    if cfg.faults and backend != "sim":
        raise ConfigError(f"faults: {len(cfg.faults)} configured, but faults are injected into the "
                          "simulated rig only (backend sim)")
    if any(f.kind == "corrupt" for f in cfg.faults):  # the embedded sim is an in-process CAN bus
        raise ConfigError("faults: corrupt flips bytes of the serial link: use rig sim-serve --attach serial "
                          "and a bus.kind serial config, not the embedded simulated rig")
    if pace and backend != "sim":
        raise ConfigError("--pace: the real rig is paced by the wall clock already; pace is for backend sim")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise RigError(f"duration must be a positive number of seconds, got {duration}")


def run_experiment(
    cfg: RigConfig,
    *,
    controller: str | None = None,
    backend: BackendKind = "sim",
    out: str | Path = "runs",
    exact_out: bool = False,
    seed: int | None = None,
    duration: float | None = None,
    progress: Progress | None = None,
    publishers: Sequence[Any] = (),
    pace: bool = False,
) -> RunResult:
    """Run one controller through the experiment and leave a complete run folder behind.

    `publishers` get every row as it is recorded (`on_row(values)`), every bus frame if they have
    `on_frame(msg)`, and `close()` at the end (a live view such as the Foxglove server): none may block.
    `pace` holds the simulated rig's lockstep to the wall clock (the same run at the real rig's speed).
    """
    _refuse(cfg, backend, duration, pace)
    cfg = resolve(cfg, controller, seed)
    name = cfg.control.controller
    # every catchable signal stops the run safely, from here until stop.json and finish() (rig.safety.signals)
    with run_signals() as signals:
        try:
            folder = RunFolder.create(out, name, exact=exact_out)
        except OSError as exc:
            raise RigError(f"cannot create a run folder under {out}: {exc.strerror or exc}") from None
        total = duration if duration is not None else cfg.task.trajectory.duration
        claim(folder.path, cfg, total)  # pre-flight: room for every file, reserved, or one line and no folder
        loop = _Loop(cfg, folder, backend, int(round(total * cfg.timing.rate_hz)) + 1, progress, publishers,
                     pace)
        try:
            stop = loop.run()
        except (Terminated, KeyboardInterrupt) as exc:  # outside the loop: nothing was moving
            check = exc.check if isinstance(exc, Terminated) else "sigint"
            stop = StopReason(False, f"stopped before the loop ran ({check})", check=check)
        finally:
            signals.hold()  # stopped: from here on a signal is counted, never acted on
            loop.close()
        folder.write_stop(stop)  # first: whatever happens next, why it stopped is on disk
        metrics = loop.finish()
    return RunResult(folder.path, name, stop, metrics, loop.completed)


def _write_catalogue(cfg: RigConfig, folder: RunFolder) -> None:
    """The catalogue expanded to this rig's node ids, so `cantools decode catalogue.dbc < bus.log` works."""
    from firmware_protocol.expand import expanded_dbc

    nodes = {"HOST": [0], "JOINT": [j.node_id for j in cfg.joints], "DAQ": [cfg.sensor.node_id]}
    folder.file(RunFolder.CATALOGUE).write_text(expanded_dbc(nodes), encoding="utf-8")


class _Loop:
    """The run's folder files and its cycle loop; `run()` returns why it stopped, `finish()` the metrics."""

    def __init__(self, cfg: RigConfig, folder: RunFolder, backend: BackendKind, n_cycles: int,
                 progress: Progress | None, publishers: Sequence[Any], pace: bool = False) -> None:
        self.cfg = cfg
        self.pace = pace
        self.folder = folder
        self.backend = backend
        self.n_cycles = n_cycles
        self.progress = progress
        self.publishers = tuple(publishers)
        self.completed = 0
        self.meta_written = False
        self.columns = rowmod.columns(cfg.n_joints)
        self.record: RecordWriter | None = None
        self.extra: dict[str, object] = {}

    def run(self) -> StopReason:
        cfg = self.cfg
        cycle_no: int | None = None
        t_now: float | None = None
        try:
            self.record = RecordWriter(self.folder.file(RECORD), self.columns, rows_hint=self.n_cycles)
            _write_catalogue(cfg, self.folder)
            write_urdf(cfg, self.folder.path)  # robot.urdf: the arm for Foxglove's 3D panel and URDF tools
            with RunStack() as stack:  # its unwinding is never cut short by a signal
                be = stack.enter_context(open_backend(cfg, self.backend, seed=cfg.seed, pace=self.pace))
                trace = stack.enter_context(BusTrace(self.folder.file(RunFolder.TRACE)))
                transport = be.transport
                transport.tap = _taps(trace, [p.on_frame for p in self.publishers if hasattr(p, "on_frame")])
                stack.callback(self._keep_transport_stats, transport)
                from rig.control import make_controller
                from rig.estimation import make_estimator
                from rig.hal import Rig

                rig = stack.enter_context(Rig(be.cfg, transport, clock=be.clock))
                supervisor = Supervisor(cfg)
                # meta.yaml once the cores that run are known: the HAL's data path (the catalogue may need
                # the Python one), the supervisor's screen (it declines a rig it does not model) and the
                # simulated rig's (a fault or a plant may need Python); a run that stops before this point
                # gets it from finish().
                self._write_meta(be.about.get("sim_core"), hal_core=_unless_compiled(rig.core),
                                 safety_core=_unless_compiled(supervisor.core))
                stack.callback(self._keep_clamps, supervisor)
                stack.enter_context(operator_estop(supervisor.request_estop))
                cycle = Cycle(cfg, make_estimator(cfg), make_controller(cfg), supervisor, be.truth)
                rig.configure()
                # No cyclic garbage collection inside the loop: a full collection pauses for milliseconds,
                # and a cycle makes no reference cycles (its objects go by reference counting). Objects
                # made so far are frozen out of later collections; collection resumes on the way out.
                # Collected before activate: once the drives are enabled, their watchdogs want a torque
                # command within watchdog_s, and the first cycle follows activate at once.
                # Only the young generations are collected (< 1 ms; a full collection of the start-up's
                # heap took 50-120 ms here): the garbage left in the old one is frozen with the rest and
                # collected after the run, which costs memory only, never a pause.
                gc.collect(1)
                gc.freeze()
                gc.disable()
                stack.callback(gc.unfreeze)
                stack.callback(gc.enable)
                rig.activate()
                trace.commit()
                append, commit = self.record.append, trace.commit
                publishers, progress, n = self.publishers, self.progress, self.n_cycles
                overruns = 0
                thread_time, values = time.thread_time, cycle.values
                # where overrun, late_us, compute_us go: the row's layout, as for everything else in it
                loop_at = rowmod.layout(cfg.n_joints)[rowmod.LOOP_FIELDS[0]].start
                for k in range(n):
                    cycle_no = k
                    state = rig.cycle()
                    # CPU time of this thread: estimation, supervisor, controller, encode (and, in lockstep,
                    # the simulated drives' handling of the torque frame, which runs inside write()).
                    start = thread_time()
                    t_now = state.t
                    flat = values(state)  # the row's floats; what to send is in cycle.tau
                    rig.write(cycle.tau)
                    compute_us = (thread_time() - start) * 1e6
                    overran = float(state.overruns > overruns)
                    overruns = state.overruns
                    flat[loop_at:] = (overran, state.late * 1e6, compute_us)
                    commit()  # the cycle's frames first: a row in the record means its frames are in bus.log
                    append(flat)
                    self.completed = k + 1
                    for p in publishers:
                        p.on_row(flat)
                    if progress is not None:
                        progress(k + 1, n)
            return StopReason(True, "completed", cycle=self.completed - 1, t=t_now)
        except SafetyTrip as exc:
            return exc.trip.stop_reason()
        except KeyboardInterrupt:
            return StopReason(False, "interrupted by the operator (SIGINT)", cycle=cycle_no, t=t_now,
                              check="sigint")
        except Terminated as exc:
            return StopReason(False, str(exc), cycle=cycle_no, t=t_now, check=exc.check)
        except BusLost as exc:
            return bus_lost(exc, min(j.motor.watchdog_s for j in cfg.joints), cycle_no, t_now)
        except (RigError, RecordError) as exc:  # RecordError: the disk is full, say
            return StopReason(False, str(exc), cycle=cycle_no, t=t_now)
        except Exception as exc:  # a bug: the rig is already in its safe state; say so in one line
            path = self.folder.file("traceback.txt")
            path.write_text(traceback.format_exc(), encoding="utf-8")
            return StopReason(False, f"{type(exc).__name__}: {exc} (traceback in {path})", cycle=cycle_no,
                              t=t_now, check="exception")

    def _keep_transport_stats(self, transport: Any) -> None:
        self.extra["transport"] = dict(transport.stats)

    def _keep_clamps(self, supervisor: Supervisor) -> None:
        self.extra["torque_clamps"] = int(sum(supervisor.clamps))

    def close(self) -> None:
        if self.record is not None:
            self.record.close()
        for p in self.publishers:
            with contextlib.suppress(Exception):
                p.close()

    def _write_meta(self, sim_core: str | None = None, hal_core: str | None = None,
                    safety_core: str | None = None) -> None:
        cfg = self.cfg
        actual = {"sim": sim_core, "hal": hal_core, "safety": safety_core}
        self.folder.write_meta(cfg, controller=cfg.control.controller, backend=self.backend, seed=cfg.seed,
                               pid=os.getpid(),
                               cores={**cores(self.backend), **{k: v for k, v in actual.items() if v}},
                               calibration=file_record(cfg.sensor.calibration))
        self.meta_written = True

    def finish(self) -> dict:
        """samples.csv, samples.mat and metrics.json from the rows in memory (not read back from disk);
        meta.yaml if the run stopped before it was written (a simulated rig that could not be made)."""
        if not self.meta_written:
            self._write_meta()
        names = [c.name for c in self.columns]
        # the record's own bytes (what samples.bin holds), not a table rebuilt from per-cycle lists
        data = self.record.table() if self.record is not None else np.empty((0, len(names)))
        write_csv(self.folder.file(RunFolder.SAMPLES), names, data)
        if len(data):
            write_mat(self.folder.file(RunFolder.MAT), names, data, [c.unit for c in self.columns])
        from rig.model.constraint import LineConstraint

        rule = LineConstraint.from_config(self.cfg)
        metrics = run_metrics(names, data, self.cfg.n_joints, self.extra, rule)
        self.folder.write_metrics(metrics)
        return metrics


def _taps(trace: Callable[[Any], None], more: list[Callable[[Any], None]]) -> Callable[[Any], None]:
    """The transport's one tap: the trace, and each publisher that wants the raw frames (a live view)."""
    if not more:
        return trace

    def tap(msg: Any) -> None:
        trace(msg)
        for f in more:
            f(msg)

    return tap


def _unless_compiled(core: str) -> str | None:
    """A component's own core for meta.yaml when it is not "compiled" (then cores() says which module)."""
    return None if core == "compiled" else core


def cores(backend: BackendKind) -> dict[str, str]:
    """Which implementations run: the host kernel, the HAL's data path, the text writers, the supervisor's
    screen, the serial framing and (sim) the simulated nodes, compiled or Python (the automatic choice;
    the run's own Rig and SimRig may decline)."""
    from firmware_protocol import framing_core
    from rig import kernel_core
    from rig.hal import compiled as hal_compiled
    from rig.runlog import textcore
    from rig.safety import screen

    out = {"host": kernel_core(), "hal": hal_compiled.describe(), "text": textcore.describe(),
           "safety": screen.describe(), "framing": framing_core.describe()}
    if backend == "sim":
        out["sim"] = sim_core()
    return out

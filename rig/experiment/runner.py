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
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rig.calibration.record import file_record
from rig.config import ConfigError, RigConfig
from rig.errors import BusLost, RigError, Terminated
from rig.export.urdf import write_urdf
from rig.homing import check_boots, homed_config
from rig.homing.zerofile import refuse_unhomed
from rig.runlog import RunFolder, StopReason
from rig.runlog.export import INT_COLS, RECORD, write_csv, write_mat
from rig.runlog.record import RecordError, RecordWriter
from rig.runlog.space import claim
from rig.safety import SafetyTrip, Supervisor
from rig.safety.operator import operator_estop
from rig.safety.signals import RunStack, run_signals
from rig.safety.stops import bus_lost

from . import row as rowmod
from .approach import experiment_rows, run_approach
from .backend import BackendKind, open_backend
from .cycle import Cycle
from .lateness import histogram
from .metrics import run_metrics
from .trace import BusTrace, NoTrace

if TYPE_CHECKING:
    from rig.realtime import RealtimeRecord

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
    refuse_unhomed(cfg, backend)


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
    law: Callable[[RigConfig], Any] | None = None,
    label: str | None = None,
    realtime: RealtimeRecord | None = None,
) -> RunResult:
    """Run one controller through the experiment and leave a complete run folder behind.

    `publishers` get every row as it is recorded (`on_row(values)`), every bus frame if they have
    `on_frame(msg)`, and `close()` at the end (a live view such as the Foxglove server): none may block.
    `pace` holds the simulated rig's lockstep to the wall clock (the same run at the real rig's speed).
    `law(cfg)` makes the controller instead of cfg.control's (rig excite's joint tracking), `label` names
    the folder; without `law` the experiment needs the rule.
    `realtime`: what rig.realtime.enter_realtime granted; the memory is locked before activation if it
    was asked for, and the record goes into meta.yaml and metrics.json.
    """
    _refuse(cfg, backend, duration, pace)
    if law is None and cfg.task.constraint is None:
        raise ConfigError("task.constraint is null (free space): the experiment of Section 7 (Table 4) needs "
                          "the rule; rig excite runs in free space")
    cfg = resolve(cfg, controller, seed)
    name = label or cfg.control.controller
    # every catchable signal stops the run safely, from here until stop.json and finish() (rig.safety.signals)
    with run_signals() as signals:
        try:
            folder = RunFolder.create(out, name, exact=exact_out)
        except OSError as exc:
            raise RigError(f"cannot create a run folder under {out}: {exc.strerror or exc}") from None
        total = duration if duration is not None else cfg.task.trajectory.duration
        claim(folder.path, cfg, total)  # pre-flight: room for every file, reserved, or one line and no folder
        loop = _Loop(cfg, folder, backend, int(round(total * cfg.timing.rate_hz)) + 1, progress, publishers,
                     pace, realtime)
        loop.law = law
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
                 progress: Progress | None, publishers: Sequence[Any], pace: bool = False,
                 realtime: RealtimeRecord | None = None) -> None:
        self.cfg = cfg
        self.realtime = realtime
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
        self.law: Callable[[RigConfig], Any] | None = None  # run_experiment's law

    def run(self) -> StopReason:
        """Open the rig (every way out from here ends in its safe state), step it, say why it stopped."""
        self._cycle_no: int | None = None  # the cycle running when it stopped, and its time (stop.json)
        self._t_now: float | None = None
        try:
            self.record = RecordWriter(self.folder.file(RECORD), self.columns, rows_hint=self.n_cycles)
            if "trace" in self.cfg.run.outputs:  # what a run writes besides the record (rig.config.run)
                _write_catalogue(self.cfg, self.folder)
            write_urdf(self.cfg, self.folder.path)  # robot.urdf: for Foxglove's 3D panel and URDF tools
            with RunStack() as stack:  # its unwinding is never cut short by a signal
                rig, cycle, commit = self._open(stack)
                self._step(rig, cycle, commit)
            return StopReason(True, "completed", cycle=self.completed - 1, t=self._t_now)
        except SafetyTrip as exc:
            return exc.trip.stop_reason()
        except KeyboardInterrupt:
            return StopReason(False, "interrupted by the operator (SIGINT)", cycle=self._cycle_no,
                              t=self._t_now, check="sigint")
        except Terminated as exc:
            return StopReason(False, str(exc), cycle=self._cycle_no, t=self._t_now, check=exc.check)
        except BusLost as exc:
            watchdog_s = min(j.motor.watchdog_s for j in self.cfg.joints)
            return bus_lost(exc, watchdog_s, self._cycle_no, self._t_now)
        except (RigError, RecordError) as exc:  # RecordError: the disk is full, say
            return StopReason(False, str(exc), cycle=self._cycle_no, t=self._t_now)
        except Exception as exc:  # a bug: the rig is already in its safe state; say so in one line
            path = self.folder.file("traceback.txt")
            path.write_text(traceback.format_exc(), encoding="utf-8")
            return StopReason(False, f"{type(exc).__name__}: {exc} (traceback in {path})",
                              cycle=self._cycle_no, t=self._t_now, check="exception")

    def _open(self, stack: contextlib.ExitStack) -> tuple[Any, Cycle, Callable[[], None]]:
        """The backend, the trace, the HAL, the supervisor and the cycle, configured and activated, each
        undone by `stack` (a RunStack: no signal raises into its unwinding) on the way out in the reverse
        order: the operator's e-stop released, the HAL's safe state (Rig.__exit__), the backend closed."""
        cfg = self.cfg
        be = stack.enter_context(open_backend(cfg, self.backend, seed=cfg.seed, pace=self.pace))
        trace = stack.enter_context(BusTrace(self.folder.file(RunFolder.TRACE)) if "trace" in cfg.run.outputs
                                    else NoTrace())
        transport = be.transport
        transport.tap = _taps(trace, [p.on_frame for p in self.publishers if hasattr(p, "on_frame")])
        stack.callback(self._keep_transport_stats, transport)
        from rig import kernel
        from rig.control import make_controller
        from rig.estimation import make_estimator
        from rig.hal import Rig

        rig = stack.enter_context(Rig(homed_config(be.cfg), transport, clock=be.clock))
        supervisor = Supervisor(cfg)
        estimator, controller = make_estimator(cfg), (self.law or make_controller)(cfg)
        self._lock_memory()
        # meta.yaml once the objects that run exist, each saying which implementation it is: the HAL's
        # data path (the catalogue may need the Python one), the supervisor's screen (it declines a rig it
        # does not model), the estimator and the controller (only some have a compiled kernel), the
        # simulated rig's (a fault or a plant may need Python). A run that stops before this point gets
        # the automatic choices from finish().
        self._write_meta({"host": kernel.ran(estimator, controller), "hal": rig.core,
                          "safety": supervisor.core, "sim": be.about.get("sim_core"),
                          "framing": getattr(transport, "framing_core", None)}, ran=be.cfg)
        stack.callback(self._keep_clamps, supervisor)
        stack.enter_context(operator_estop(supervisor.request_estop))
        cycle = Cycle(cfg, estimator, controller, supervisor, be.truth)
        rig.configure()
        check_boots(cfg, rig.boots())  # a drive that powered up since homing lost its count
        run_approach(cfg, self.backend, rig, supervisor, be.truth, self.record.append, trace.commit)
        # Collected before activate: once the drives are enabled, their watchdogs want a torque command
        # within watchdog_s, and the first cycle follows activate at once.
        stack.enter_context(_no_cyclic_collection())
        rig.activate()
        trace.commit()
        return rig, cycle, trace.commit

    def _step(self, rig: Any, cycle: Cycle, commit: Callable[[], None]) -> None:
        """The cycles: the state, the row and the command, the command sent, the row stored."""
        append = self.record.append
        publishers, progress, n = self.publishers, self.progress, self.n_cycles
        overruns = 0
        thread_time, values, write = time.thread_time, cycle.values, rig.write
        loop_fields = rowmod.loop_slice(self.cfg.n_joints)  # overrun, late_us, compute_us: known after write
        k = t_now = None
        try:
            for k in range(n):
                state = rig.cycle()
                # CPU time of this thread: estimation, supervisor, controller, encode (and, in lockstep,
                # the simulated drives' handling of the torque frame, which runs inside write()).
                start = thread_time()
                t_now = state.t
                flat, tau = values(state)
                write(tau)
                compute_us = (thread_time() - start) * 1e6
                overran = float(state.overruns > overruns)
                overruns = state.overruns
                flat[loop_fields] = (overran, state.late * 1e6, compute_us)
                commit()  # the cycle's frames first: a row in the record means its frames are in bus.log
                append(flat)
                self.completed = k + 1
                for p in publishers:
                    p.on_row(flat)
                if progress is not None:
                    progress(k + 1, n)
        finally:
            self._cycle_no, self._t_now = k, t_now

    def _keep_transport_stats(self, transport: Any) -> None:
        self.extra["transport"] = dict(transport.stats)

    def _keep_clamps(self, supervisor: Supervisor) -> None:
        self.extra["torque_clamps"] = int(sum(supervisor.clamps))

    def _lock_memory(self) -> None:
        """mlockall once the run's buffers exist, if asked: before activation, because the first lock
        faults in the whole address space (docs/performance.md), far longer than a drive's watchdog allows
        between activate and the first command; what is allocated later is locked as it is allocated
        (MCL_FUTURE). The record's mapping is given back (rig.realtime). Before meta.yaml, which says
        what was granted."""
        rt = self.realtime
        if rt is None or not rt.asked_lock:
            return
        from rig.realtime import lock_memory

        mapped = self.record.mapping if self.record is not None else None
        try:
            lock_memory(rt, exclude=[(RECORD, mapped)] if mapped is not None else [])
        except RigError as exc:
            rt.refused = str(exc)
            raise

    def close(self) -> None:
        if self.realtime is not None and self.realtime.locked:
            from rig.realtime import unlock_memory

            unlock_memory()  # the rig is in its safe state by now; the files at the end need no lock
        if self.record is not None:
            self.record.close()
        for p in self.publishers:
            with contextlib.suppress(Exception):
                p.close()

    def _write_meta(self, actual: dict[str, str | None] | None = None, ran: RigConfig | None = None) -> None:
        """`ran`: the config the host opened (sim: its bus the uarm-sim channel, not the file's)."""
        cfg = self.cfg
        self.folder.write_meta(ran or cfg, controller=cfg.control.controller, backend=self.backend,
                               seed=cfg.seed, pid=os.getpid(), cores=cores(self.backend, actual),
                               calibration=file_record(cfg.sensor.calibration),
                               zero_file=file_record(cfg.homing.zero_file),
                               **({"realtime": self.realtime.as_dict()} if self.realtime is not None else {}))
        self.meta_written = True

    def finish(self) -> dict:
        """samples.csv, samples.mat and metrics.json from the rows in memory (not read back from disk);
        meta.yaml if the run stopped before it was written (a simulated rig that could not be made)."""
        if not self.meta_written:
            self._write_meta()
        names = [c.name for c in self.columns]
        # the record's own bytes (what samples.bin holds), not a table rebuilt from per-cycle lists
        data = self.record.table() if self.record is not None else np.empty((0, len(names)))
        if "csv" in self.cfg.run.outputs:
            write_csv(self.folder.file(RunFolder.SAMPLES), names, data, units=[c.unit for c in self.columns],
                      int_cols=INT_COLS)
        if len(data) and "mat" in self.cfg.run.outputs:
            write_mat(self.folder.file(RunFolder.MAT), names, data, [c.unit for c in self.columns])
        from rig.model.constraint import LineConstraint

        rule = LineConstraint.from_config(self.cfg) if self.cfg.task.constraint is not None else None
        timing = self.cfg.timing
        self.extra["late_us_histogram"] = histogram(data[:, names.index("late_us")], timing.period,
                                                    timing.deadline_fraction)
        if self.realtime is not None:
            self.extra["realtime"] = self.realtime.as_dict()
        metrics = run_metrics(names, experiment_rows(names, data), self.cfg.n_joints, self.extra, rule)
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


@contextlib.contextmanager
def _no_cyclic_collection() -> Iterator[None]:
    """No cyclic garbage collection inside the loop: a full collection pauses for milliseconds, and a cycle
    makes no reference cycles (its objects go by reference counting). Objects made so far are frozen out of
    later collections; collection resumes on the way out. Only the young generations are collected first
    (a full collection of the start-up's heap pauses for tens of milliseconds): the garbage left in the
    old one is frozen with the rest and collected after the run, which costs memory only, never a pause."""
    gc.collect(1)
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
        gc.unfreeze()


def cores(backend: BackendKind, actual: Mapping[str, str | None] | None = None) -> dict[str, str]:
    """meta.yaml's cores: firmware_protocol.cores' line for each component, as the run's own objects
    report it where `actual` has them (the simulated rig's only for backend sim)."""
    from firmware_protocol.cores import report

    out = report({k: v for k, v in (actual or {}).items() if v})
    if backend != "sim":
        del out["sim"]
    return out

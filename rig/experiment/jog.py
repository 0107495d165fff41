"""rig jog: the tip along the rule, under NOM with the supervisor active, the safe state at the end on
every way out; the arm must be homed (the zero file checked as for a run).

`jog` (rig jog --to): to a mark (start, end, or mm along it from the start) with the return to the
start's motion (rig.experiment.approach.move: a quintic in q1, a hold until settled).
`KeyJog` (rig jog, the keys): the control loop on a thread of its own at the rig's rate, its reference
from the keys (rig.experiment.jog_motion); the UI's thread presses keys and reads `shown`.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from rig.config import RigConfig
from rig.homing import check_boots, homed_config
from rig.homing.zerofile import refuse_unhomed
from rig.model.rule_pose import Where, pose_at, where_is

from .approach import move, plan_approach, read_pose
from .jog_motion import JogMotion


@dataclass(frozen=True)
class Jogged:
    before_m: float  # the tip along the rule before and after, m from the start
    after_m: float
    moved: bool
    cycles: int


@dataclass
class Opened:
    rig: Any  # rig.hal.Rig, configured, inactive
    supervisor: Any  # rig.safety.Supervisor of cfg: the experiment's limits
    backend: Any  # rig.experiment.backend.Backend


@contextlib.contextmanager
def opened(cfg: RigConfig, backend: str, seed: int | None, *, pace: bool = False,
           stdin_estop: bool = True) -> Iterator[Opened]:
    """The homed rig configured (its boots checked against the zero file), the supervisor, and the
    operator's e-stop (SIGUSR1; `e` + Enter unless stdin_estop is false) for the block; the safe state
    after it whatever happens (Rig's exit)."""
    from rig.experiment.backend import open_backend
    from rig.hal import Rig
    from rig.safety import Supervisor
    from rig.safety.operator import operator_estop
    from rig.safety.signals import RunStack, run_signals

    refuse_unhomed(cfg, backend)
    # every catchable signal stops the move through the safe state, as for a run (rig.safety.signals)
    with run_signals(), RunStack() as stack:
        be = stack.enter_context(open_backend(cfg, backend, seed=cfg.seed if seed is None else seed,
                                              pace=pace))
        rig = stack.enter_context(Rig(homed_config(be.cfg), be.transport, clock=be.clock))
        rig.configure()
        check_boots(cfg, rig.boots())
        supervisor = Supervisor(cfg)
        stack.enter_context(operator_estop(supervisor.request_estop, stdin=stdin_estop))
        yield Opened(rig, supervisor, be)


def jog(cfg: RigConfig, where: Where, *, backend: str = "rig", seed: int | None = None) -> Jogged:
    """Move the tip to `where` on the rule and read where it settled."""
    target = float(pose_at(cfg, where)[0])
    rows: list[list[float]] = []
    with opened(cfg, backend, seed) as o:
        before = read_pose(o.rig)
        plan = plan_approach(cfg, before, target)
        if plan is not None:
            move(cfg, o.rig, o.supervisor, o.backend.truth, plan, rows)
        after = read_pose(o.rig) if plan is not None else before
    return Jogged(where_is(cfg, before)[0], where_is(cfg, np.asarray(after))[0], plan is not None, len(rows))


@dataclass(frozen=True)
class Shown:
    """What the loop last measured and did, for the screen (one object, replaced each cycle)."""

    cycle: int
    t: float  # s, the loop's own time
    q: tuple[float, ...]  # rad
    wrench: tuple[float, ...]  # N, N·m
    target: float  # rad/s of q1, what the keys ask for
    dq1d: float  # rad/s of q1, the reference's


class KeyJog:
    """The keyboard jog's control loop: `with KeyJog(cfg) as j:` reads the pose (refusing one it must not
    move from, before anything moves), enables the drives and runs the loop on its thread; `j.key(±1)`
    presses, `j.estop()` trips the supervisor; leaving the block stops the loop and leaves the rig in the
    safe state. The loop ends by itself on a trip (`j.trip`); any other failure is `j.error`, raised again
    when the block ends (and `j.check()` raises it at once)."""

    JOIN_S = 5.0  # s for the loop to see the stop flag: one cycle's deadline, with room for a slow CI

    def __init__(self, cfg: RigConfig, *, backend: str = "rig", seed: int | None = None,
                 pace: bool = True) -> None:
        self.cfg, self.backend, self.seed, self.pace = cfg, backend, seed, pace
        self.motion: JogMotion | None = None
        self.shown: Shown | None = None
        self.trip: Any = None  # rig.safety.Trip that ended the loop
        self.error: BaseException | None = None
        self.done = threading.Event()  # the loop has ended, the drives braked (by the loop's own finally)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._stack = contextlib.ExitStack()
        self._opened: Opened | None = None

    def __enter__(self) -> KeyJog:
        try:
            self._start()
        except BaseException:
            self._stack.close()
            raise
        return self

    def _start(self) -> None:
        from rig.control import make_controller
        from rig.estimation import make_estimator

        from .cycle import Cycle

        cfg = self.cfg
        o = self._opened = self._stack.enter_context(
            opened(cfg, self.backend, self.seed, pace=self.pace, stdin_estop=False))
        q = read_pose(o.rig)
        plan_approach(cfg, q, float(q[0]) if np.isfinite(q).all() else None)  # refuses: off the rule, ...
        self.motion = JogMotion.from_config(cfg, float(q[0]))
        controller = make_controller(cfg, "nom", core="python")  # the law reads its reference each cycle
        controller.reference = self.motion
        self._cycle = Cycle(cfg, make_estimator(cfg), controller, o.supervisor, o.backend.truth)
        # The loop waits in the bus's receive (the GIL released); the UI must hand the GIL back well
        # within a cycle when the loop's frames are in, not after the default 5 ms.
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, cfg.timing.period / 10.0))
        self._stack.callback(sys.setswitchinterval, self._switch)
        self._thread = threading.Thread(target=self._run, name="jog-loop", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from rig.safety import SafetyTrip

        o, motion, cycle = self._opened, self.motion, self._cycle
        assert o is not None and motion is not None
        rig = o.rig
        try:
            rig.activate()
            try:
                while not self._stop.is_set():
                    state = rig.cycle()
                    motion.advance(state.t)
                    _, tau = cycle.values(state)
                    rig.write(tau)
                    self.shown = Shown(state.cycle, state.t, tuple(map(float, state.q)),
                                       tuple(map(float, state.wrench)), motion.target, motion.q1(state.t)[1])
            finally:
                rig.deactivate()  # zero torque, brakes on, drives disabled: before anyone is told
        except SafetyTrip as trip:
            self.trip = trip.trip
        except BaseException as exc:  # kept for the UI's thread, which raises it: nothing swallowed here
            self.error = exc
        finally:
            self.done.set()

    def key(self, direction: int) -> None:
        """A key press or repeat: +1 toward the end mark, -1 toward the start."""
        if self.motion is not None:
            self.motion.key(direction)

    def estop(self, source: str = "'e' on the jog screen") -> None:
        if self._opened is not None:
            self._opened.supervisor.request_estop(source)

    def check(self) -> None:
        """Raise the loop's failure, if it failed."""
        if self.error is not None:
            raise self.error

    def stop(self) -> None:
        """Stop the loop (joined, bounded) and leave the rig in the safe state; the loop's failure raised."""
        self._stop.set()
        try:
            if self._thread is not None:
                self._thread.join(self.JOIN_S)
                if self._thread.is_alive():
                    raise RuntimeError(f"rig jog: the control loop did not stop within {self.JOIN_S:g} s")
        finally:
            self._stack.close()  # Rig's exit: the safe state again, then the transport and the backend
        self.check()

    def __exit__(self, *exc: object) -> None:
        self.stop()

"""rig jog --to: move the tip along the rule to a mark (start, end, or mm along it from the start), with the
return to the start's motion (rig.experiment.approach.move: a quintic in q1 under NOM, the supervisor
active, a hold until settled), and the safe state at the end on every way out. The arm must be homed (the
zero file checked as for a run)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.config import RigConfig
from rig.homing import check_boots, homed_config
from rig.homing.zerofile import refuse_unhomed
from rig.model.rule_pose import Where, pose_at, where_is

from .approach import move, plan_approach, read_pose


@dataclass(frozen=True)
class Jogged:
    before_m: float  # the tip along the rule before and after, m from the start
    after_m: float
    moved: bool
    cycles: int


def jog(cfg: RigConfig, where: Where, *, backend: str = "rig", seed: int | None = None) -> Jogged:
    """Move the tip to `where` on the rule and read where it settled."""
    from rig.experiment.backend import open_backend
    from rig.hal import Rig
    from rig.safety import Supervisor
    from rig.safety.operator import operator_estop
    from rig.safety.signals import RunStack, run_signals

    refuse_unhomed(cfg, backend)
    target = float(pose_at(cfg, where)[0])
    rows: list[list[float]] = []
    # every catchable signal stops the move through the safe state, as for a run (rig.safety.signals)
    with run_signals(), RunStack() as stack:
        be = stack.enter_context(open_backend(cfg, backend, seed=cfg.seed if seed is None else seed))
        rig = stack.enter_context(Rig(homed_config(be.cfg), be.transport, clock=be.clock))
        rig.configure()
        check_boots(cfg, rig.boots())
        supervisor = Supervisor(cfg)
        stack.enter_context(operator_estop(supervisor.request_estop))
        before = read_pose(rig)
        plan = plan_approach(cfg, before, target)
        if plan is not None:
            move(cfg, rig, supervisor, be.truth, plan, rows)
        after = read_pose(rig) if plan is not None else before
    return Jogged(where_is(cfg, before)[0], where_is(cfg, np.asarray(after))[0], plan is not None, len(rows))

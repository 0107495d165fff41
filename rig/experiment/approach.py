"""The return to the start: before the experiment, the arm moves along the rule from where it is to the
trajectory's start, under the nominal controller with the run's own supervisor, then holds until settled.

Its reference is a quintic in q1 (the experiment's own shape, rig.model.reference) from the pose read to
the start, over the shortest T its peaks allow: peak velocity 1.875 Δ/T ≤ approach.max_velocity and peak
acceleration 5.7735 Δ/T² ≤ approach.max_acceleration (10τ³ − 15τ⁴ + 6τ⁵: 30/16 at τ = ½, 10/√3 at
τ = ½ ∓ √3/6). The pose is read sensor only (drives disabled, brakes on); a pose off the rule, on the
other σ branch or with the way to the start out of reach is refused before anything moves.

Its rows go to the record before the experiment's, with t < 0 (the last one at −period) and `phase`
APPROACH or HOLD; the experiment's rows have phase EXPERIMENT and start at t = 0 (the drives are braked
and enabled again between: the rig's clock restarts there). Table 4 is computed from the experiment's rows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rig.config import RigConfig
from rig.errors import RigError
from rig.model.constraint import ConstraintError, LineConstraint
from rig.model.reference import JointReference
from rig.model.rule_pose import where_is

from . import row as rowmod

EXPERIMENT, APPROACH, HOLD = 0.0, 1.0, 2.0  # the phase column
PEAK_VELOCITY = 1.875  # max of d/dτ (10τ³ − 15τ⁴ + 6τ⁵), at τ = 1/2
PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)  # max of |d²/dτ²|, 5.7735 at τ = 1/2 ∓ √3/6
LINK3_TOLERANCE_RAD = math.radians(2.0)  # link 3's angle to the rule: the rule's own jig holds it closer
REACH_SAMPLES = 64  # σ checked at this many q1 between the pose and the start
POSE_CYCLES = 50  # cycles to read a complete pose in: 50 ms at 1 kHz, the brakes on


class ApproachError(RigError):
    """The arm cannot be brought back to the start along the rule (from where it is), or did not settle."""


@dataclass(frozen=True)
class ApproachPlan:
    q1_from: float
    q1_to: float
    duration: float  # s, the quintic's T


def duration_for(delta: float, max_velocity: float, max_acceleration: float) -> float:
    """The shortest T whose quintic over |delta| keeps both peaks within their limits."""
    d = abs(delta)
    return max(PEAK_VELOCITY * d / max_velocity, math.sqrt(PEAK_ACCELERATION * d / max_acceleration))


def plan_approach(cfg: RigConfig, q: np.ndarray, target: float | None = None) -> ApproachPlan | None:
    """The approach from pose q (rad) to the start (or to q1 = `target` on the rule: rig jog), None when q
    is there already; ApproachError, naming what is wrong and what to do, when the arm must not move."""
    con = LineConstraint.from_config(cfg)
    q = np.asarray(q, dtype=float)
    deg = np.round(np.degrees(q), 2).tolist()
    if not np.isfinite(q).all():
        raise ApproachError(f"approach: the pose is not known (q = {deg} deg): check the encoders")
    s, off, angle = where_is(cfg, q, con)
    tol = cfg.homing.rule_tolerance_m
    if abs(off) > tol or abs(angle) > LINK3_TOLERANCE_RAD:
        raise ApproachError(
            f"approach: the arm is off the rule at q = {deg} deg (tip {off * 1e3:.2f} mm from it, at most "
            f"{tol * 1e3:.2f}; link 3 at {math.degrees(angle):.2f} deg to it, at most "
            f"{math.degrees(LINK3_TOLERANCE_RAD):.0f}): put it on the rule by hand, then rig home")
    try:
        branch = con.branch_of(q)
    except ConstraintError as exc:
        raise ApproachError(f"approach: {exc}: move the arm off the singular pose by hand") from None
    if branch != con.branch:
        raise ApproachError(f"approach: the arm at q = {deg} deg is on the other elbow branch than the "
                            "experiment's: it cannot get to the start along the rule; move it by hand")
    if target is None:
        target = JointReference.from_config(cfg, con).q1_start
    delta = target - float(q[0])
    if abs(delta) <= cfg.approach.settle_position_rad:  # at it already: as close as a move would settle
        return None
    for q1 in np.linspace(float(q[0]), target, REACH_SAMPLES):
        try:
            con.sigma_terms(float(q1))
        except ConstraintError as exc:
            raise ApproachError(f"approach: from {s * 1e3:.1f} mm along the rule the start is out of "
                                f"reach ({exc}); move the arm by hand") from None
    a = cfg.approach
    return ApproachPlan(float(q[0]), target, duration_for(delta, a.max_velocity, a.max_acceleration))


def approach_config(cfg: RigConfig, plan: ApproachPlan) -> RigConfig:
    """cfg with the move as its trajectory (the same rule and branch: the elbow keeps its sign along a
    branch within reach) and NOM as its controller."""
    con = LineConstraint.from_config(cfg)
    here = con.full(plan.q1_from)
    x, y, _ = con.end_effector(here)
    x1, y1, _ = con.end_effector(con.full(plan.q1_to))
    trajectory = cfg.task.trajectory.model_copy(update={
        "start": (x, y), "end": (x1, y1), "duration": plan.duration,
        "elbow": "positive" if here[1] > 0 else "negative"})
    constraint = cfg.task.constraint.model_copy(update={"beta": con.beta, "b": con.b})
    task = cfg.task.model_copy(update={"trajectory": trajectory, "constraint": constraint})
    control = cfg.control.model_copy(update={"controller": "nom"})
    return cfg.model_copy(update={"task": task, "control": control})


def read_pose(rig: Any) -> np.ndarray:
    """q (rad) read sensor only: the drives disabled with their brakes on for the read, inactive after.
    The first cycle whose every ENC_STATE came in time, within POSE_CYCLES (a frame may miss the first
    deadlines on a wall clock); NaN where none did (plan_approach refuses it)."""
    rig.activate(drives=False)
    try:
        for _ in range(POSE_CYCLES):
            state = rig.cycle()
            q = np.asarray(state.q, dtype=float)
            if np.isfinite(q).all() and not any("ENC_STATE" in m for m in state.missing):
                return q
        return q
    finally:
        rig.deactivate()


def run_approach(cfg: RigConfig, backend: str, rig: Any, supervisor: Any, truth: Any,
                 append: Callable[[list[float]], None], commit: Callable[[], None]) -> ApproachPlan | None:
    """Before the experiment (the rig configured, inactive): read the pose; if it is not the start, move
    there and hold until settled, record the rows, and leave the rig inactive (drives braked) at the start.
    Raises ApproachError, or SafetyTrip from the supervisor (the runner's safe stop follows either).
    The embedded simulated rig in its factory state (plant.power_up null) starts at the start: no pose is
    read there, so its runs stay what they were, bit for bit."""
    if (backend == "sim" and cfg.plant.power_up is None) or cfg.task.constraint is None:
        return None  # the factory state starts at the start; in free space (no rule) there is no way back
    plan = plan_approach(cfg, read_pose(rig))
    commit()
    if plan is None:
        return None
    if not cfg.approach.enabled:
        raise ApproachError(f"approach: the arm is {math.degrees(plan.q1_from - plan.q1_to):+.2f} deg of q1 "
                            "from the start and approach.enabled is false (--no-approach): move it there "
                            "(rig jog --to start) or let the run approach")
    rows: list[list[float]] = []
    try:
        move(cfg, rig, supervisor, truth, plan, rows, commit)
    finally:
        if rows:
            at = rowmod.layout(cfg.n_joints)["t"].start
            end = rows[-1][at] + cfg.timing.period
            for flat in rows:
                flat[at] -= end
                append(flat)
    return plan


def move(cfg: RigConfig, rig: Any, supervisor: Any, truth: Any, plan: ApproachPlan, rows: list[list[float]],
         commit: Callable[[], None] = lambda: None) -> None:
    """Move along the rule by `plan` under NOM and `supervisor`, then hold until settled (bounded): the
    rig inactive (configured) before, inactive and braked after on every way out; each cycle's row (t from
    the move's start, phase APPROACH or HOLD) appended to `rows`."""
    from rig.control import make_controller
    from rig.estimation import make_estimator

    from .cycle import Cycle

    acfg = approach_config(cfg, plan)
    cycle = Cycle(acfg, make_estimator(acfg), make_controller(acfg), supervisor, truth)
    at = rowmod.layout(cfg.n_joints)
    i_phase, i_dq = at["phase"].start, at["dq"].start
    a = cfg.approach
    rig.activate()
    try:
        while True:
            state = rig.cycle()
            flat, tau = cycle.values(state)
            rig.write(tau)
            commit()
            moving = state.t < plan.duration
            flat[i_phase] = APPROACH if moving else HOLD
            rows.append(flat)
            if not moving:
                settled = (abs(float(state.q[0]) - plan.q1_to) <= a.settle_position_rad
                           and abs(flat[i_dq]) <= a.settle_velocity)
                if settled:
                    break
                if state.t > plan.duration + a.settle_timeout_s:
                    raise ApproachError(
                        f"approach: not settled at the target {a.settle_timeout_s:g} s after the move (q1 "
                        f"{math.degrees(float(state.q[0]) - plan.q1_to):+.3f} deg from it, q1 rate "
                        f"{flat[i_dq]:+.4f} rad/s; approach.settle_position_rad, settle_velocity)")
    finally:
        rig.deactivate()  # brakes on where it settled: the experiment enables the drives again, t = 0 there


def experiment_rows(names: list[str], data: np.ndarray) -> np.ndarray:
    """The rows of the experiment alone (Table 4's), without the approach's."""
    if "phase" not in names or not len(data):
        return data
    return data[data[:, names.index("phase")] == EXPERIMENT]

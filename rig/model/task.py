"""Reject a Section 7.1 task that cannot run, before anything runs: every message names its key path.

Checked: a 3-link arm; the rule resolvable (beta and b both given or both null); the trajectory's start and
end within task.constraint.on_line_tolerance of the rule (perpendicular distance) and within reach with link
3 at c; both on the one branch of σ that the start point and the elbow select; the whole reference inside
σ's domain and the joints' position limits; and the arm on one side of the rule all along the path: the
base, the elbow and the wrist strictly on the side link 3 comes from, so no link has to pass through the
rule (a rule pressed from its far side, or threaded between the links, is a collision, not a task).
The rule checked is the one the run uses: LineConstraint.from_config.
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import ConfigError, RigConfig

from .constraint import ConstraintError, LineConstraint

PATH_SAMPLES = 201  # q1d is monotonic: 201 samples of the path bound the check between them to < 0.6 deg
SIDE_MARGIN = 1e-3  # m: a joint closer to the rule than this is taken as touching it


def validate_task(cfg: RigConfig) -> None:
    """Raise ConfigError naming the key path if the task of cfg.task cannot be executed by cfg.arm."""
    if cfg.task.constraint is None:  # free space: no task on the rule (the experiment refuses it itself)
        return
    n = len(cfg.arm.links)
    if n != 3:
        raise ConfigError(f"arm.links: the rule of Section 7.1 (task.constraint) needs 3 links, got {n}")
    con_cfg, traj = cfg.task.constraint, cfg.task.trajectory
    try:
        rule = LineConstraint.rule_of(cfg)
    except ConstraintError as exc:
        raise ConfigError(str(exc)) from None
    source = "task.constraint.beta/b" if con_cfg.beta is not None else "the line through start and end"
    points = {"task.trajectory.start": traj.start, "task.trajectory.end": traj.end}
    qs = {}
    for key, (x, y) in points.items():
        d = rule.distance(x, y)
        if abs(d) > con_cfg.on_line_tolerance:
            raise ConfigError(
                f"{key}: ({x}, {y}) m is {abs(d) * 1e3:.3f} mm from the rule y = {rule.beta:g} x + {rule.b:g}"
                f" ({source}), more than task.constraint.on_line_tolerance ="
                f" {con_cfg.on_line_tolerance * 1e3:g} mm"
            )
        try:
            qs[key] = rule.inverse_kinematics(x, y, traj.elbow)
        except ConstraintError as exc:
            raise ConfigError(
                f"{key}: ({x}, {y}) m is out of reach with link 3 at c = {math.degrees(rule.c):.2f} deg:"
                f" {exc}"
            ) from None
    try:
        con = LineConstraint.from_config(cfg)  # what the run builds: the branch through the start point
        end_branch = con.branch_of(qs["task.trajectory.end"])
    except ConstraintError as exc:
        raise ConfigError(f"task.trajectory: {exc}") from None
    if end_branch != con.branch:
        raise ConfigError(
            f"task.trajectory.end: with elbow '{traj.elbow}' the end point lies on the other branch of the"
            " constraint than the start point: no motion along the rule joins them"
        )
    _check_path(cfg, con, qs["task.trajectory.start"][0], qs["task.trajectory.end"][0])


def _joint_points(con: LineConstraint, q: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    """(elbow, wrist): the ends of links 1 and 2 at q."""
    t1, t2 = q[0], q[0] + q[1]
    ex, ey = con.l1 * math.cos(t1), con.l1 * math.sin(t1)
    return (ex, ey), (ex + con.l2 * math.cos(t2), ey + con.l2 * math.sin(t2))


def _check_side(con: LineConstraint, q: np.ndarray, where: str) -> None:
    """Base, elbow and wrist strictly on the side link 3 reaches the rule from; else name task.constraint."""
    elbow, wrist = _joint_points(con, q)
    side = math.copysign(1.0, con.distance(*wrist))
    rule = f"the rule y = {con.beta:g} x + {con.b:g}"
    if side * con.distance(*wrist) < SIDE_MARGIN:
        raise ConfigError(f"task.constraint: {where} the wrist lies on {rule} (link 3 along it)")
    for name, (x, y) in (("the base", (0.0, 0.0)), ("the elbow", elbow)):
        d = side * con.distance(x, y)
        if d < SIDE_MARGIN:
            what = "lies on" if abs(d) < SIDE_MARGIN else "lies on the far side of"
            raise ConfigError(
                f"task.constraint: {where} {name} at ({x:.4f}, {y:.4f}) m {what} {rule} from the wrist:"
                " a link would have to pass through the rule"
            )


def _check_path(cfg: RigConfig, con: LineConstraint, q1_start: float, q1_end: float) -> None:
    limits = [j.position_limits for j in cfg.joints]
    for q1 in np.linspace(q1_start, q1_end, PATH_SAMPLES):
        try:
            q = con.full(float(q1))
        except ConstraintError as exc:
            raise ConfigError(
                f"task.trajectory: the path from start to end leaves the rule's reach: {exc}"
            ) from None
        for i, (lo, hi) in enumerate(limits):
            if not lo <= q[i] <= hi:
                raise ConfigError(
                    f"joints.{i}.position_limits_deg: the reference needs"
                    f" q{i + 1} = {math.degrees(q[i]):.2f} deg,"
                    f" outside [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
                )
        _check_side(con, q, f"at q1 = {math.degrees(q1):.2f} deg on the path,")

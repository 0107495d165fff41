"""Reject a Section 7.1 task that cannot run, before anything runs: every message names its key path.

Checked: a 3-link arm; the rule resolvable (beta and b both given or both null); the trajectory's start and
end within task.constraint.on_line_tolerance of the rule (perpendicular distance) and within reach with link
3 at c; both on the one branch of σ that the start point and the elbow select; and the whole reference
inside σ's domain and the joints' position limits.
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import ConfigError, RigConfig

from .constraint import ConstraintError, LineConstraint, resolve_line

PATH_SAMPLES = 201  # q1d is monotonic: 201 samples of the path bound the check between them to < 0.6 deg


def validate_task(cfg: RigConfig) -> None:
    """Raise ConfigError naming the key path if the task of cfg.task cannot be executed by cfg.arm."""
    n = len(cfg.arm.links)
    if n != 3:
        raise ConfigError(f"arm.links: the rule of Section 7.1 (task.constraint) needs 3 links, got {n}")
    con_cfg, traj = cfg.task.constraint, cfg.task.trajectory
    try:
        beta, b = resolve_line(cfg)
    except ConstraintError as exc:
        raise ConfigError(str(exc)) from None
    con = LineConstraint(tuple(lk.length for lk in cfg.arm.links), beta, b, math.radians(con_cfg.alpha_deg))
    source = "task.constraint.beta/b" if con_cfg.beta is not None else "the line through start and end"
    points = {"task.trajectory.start": traj.start, "task.trajectory.end": traj.end}
    qs = {}
    for key, (x, y) in points.items():
        d = con.distance(x, y)
        if abs(d) > con_cfg.on_line_tolerance:
            raise ConfigError(
                f"{key}: ({x}, {y}) m is {abs(d) * 1e3:.3f} mm from the rule y = {beta:g} x + {b:g}"
                f" ({source}), more than task.constraint.on_line_tolerance ="
                f" {con_cfg.on_line_tolerance * 1e3:g} mm"
            )
        try:
            qs[key] = con.inverse_kinematics(x, y, traj.elbow)
        except ConstraintError as exc:
            raise ConfigError(
                f"{key}: ({x}, {y}) m is out of reach with link 3 at c = {math.degrees(con.c):.2f} deg: {exc}"
            ) from None
    try:
        con.branch = con.branch_of(qs["task.trajectory.start"])
        end_branch = con.branch_of(qs["task.trajectory.end"])
    except ConstraintError as exc:
        raise ConfigError(f"task.trajectory: {exc}") from None
    if end_branch != con.branch:
        raise ConfigError(
            f"task.trajectory.end: with elbow '{traj.elbow}' the end point lies on the other branch of the"
            " constraint than the start point: no motion along the rule joins them"
        )
    _check_path(cfg, con, qs["task.trajectory.start"][0], qs["task.trajectory.end"][0])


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

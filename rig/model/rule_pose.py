"""Poses on the rule by name: the trajectory's start, its end, or the tip's distance along the rule.

"Along the rule" is measured from the trajectory's start toward its end (start 0, end |end − start|), so
one number names a mark on the physical rule the operator can read. Every pose is on the σ branch of the
experiment (LineConstraint.from_config): the one the controller and the plant move on.
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import RigConfig

from .constraint import ConstraintError, LineConstraint

Where = str | float  # "start", "end", or metres along the rule


def rule_axis(cfg: RigConfig) -> tuple[np.ndarray, np.ndarray]:
    """(the start point, the unit vector toward the end), m."""
    start = np.asarray(cfg.task.trajectory.start, dtype=float)
    d = np.asarray(cfg.task.trajectory.end, dtype=float) - start
    return start, d / float(np.hypot(*d))


def along(cfg: RigConfig, where: Where) -> float:
    """The distance along the rule, m, of a named mark."""
    if where == "start":
        return 0.0
    start, axis = rule_axis(cfg)
    if where == "end":
        return float(np.dot(np.asarray(cfg.task.trajectory.end, dtype=float) - start, axis))
    return float(where)


def pose_at(cfg: RigConfig, where: Where, constraint: LineConstraint | None = None) -> np.ndarray:
    """q (3,), rad: the tip on the rule at `where`, link 3 at the rule's angle, on the experiment's branch;
    ConstraintError naming the mark when the arm cannot put its tip there."""
    con = constraint if constraint is not None else LineConstraint.from_config(cfg)
    start, axis = rule_axis(cfg)
    s = along(cfg, where)
    x, y = start + s * axis
    first = cfg.task.trajectory.elbow
    for elbow in (first, "negative" if first == "positive" else "positive"):
        try:
            q = con.inverse_kinematics(x, y, elbow)
        except ConstraintError:
            continue
        if con.branch_of(q) == con.branch:
            return q
    raise ConstraintError(f"the rule at {s * 1e3:.1f} mm from the start ({x:.4f}, {y:.4f}) m is out of the "
                          "arm's reach on the experiment's branch")


def where_is(cfg: RigConfig, q: np.ndarray,
             constraint: LineConstraint | None = None) -> tuple[float, float, float]:
    """(distance along the rule from the start, distance off it, link 3's angle off the rule's, rad)."""
    con = constraint if constraint is not None else LineConstraint.from_config(cfg)
    x, y, orientation = con.end_effector(np.asarray(q, dtype=float))
    start, axis = rule_axis(cfg)
    s = float(np.dot(np.array([x, y]) - start, axis))
    return s, con.distance(x, y), math.remainder(orientation - con.c, 2.0 * math.pi)

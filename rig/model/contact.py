"""Lagrange multipliers λ of φ (f = Jcᵀλ, eq. 4) <-> the wrench [Fx, Fy, Fz, Mx, My, Mz] at the sensor.

φ1 = βx − y + b, so Jc row 1 = β Jx − Jy and Jcᵀλ = Jᵀ[βλ1, −λ1, λ2]: the rule acts on the tip with the
planar force λ1 (β, −1) and the moment λ2 about z (φ2 is link 3's angle). The sensor sits at the tip with its
x axis along link 3, at the angle c: Fx = λ1 (β cos c − sin c), Fy = −λ1 (β sin c + cos c), Mz = λ2. With
α = π/2 this is Fx = −√(1+β²) λ1, Fy = 0. Fz, Mx, My are 0 on a frictionless rule in the plane.
Back: λ1 is the least-squares fit of (Fx, Fy) on that direction (with α = π/2 it is −Fx/√(1+β²): the
paper's λ = [Fx, Mz]), λ2 = Mz. The wrench is the rule's action on the arm, in N and N·m.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .constraint import LineConstraint


@lru_cache(maxsize=16)
def _direction_of(c: float, beta: float) -> tuple[float, float]:
    return beta * math.cos(c) - math.sin(c), -(beta * math.sin(c) + math.cos(c))


def _direction(constraint: LineConstraint) -> tuple[float, float]:
    """(Fx, Fy) per unit λ1 in the sensor frame (cached: the plant asks at every cycle)."""
    return _direction_of(constraint.c, constraint.beta)


def wrench_components(lam1: float, lam2: float, constraint: LineConstraint) -> tuple[float, ...]:
    """The same map in floats: (Fx, Fy, Fz, Mx, My, Mz) for λ = (lam1, lam2)."""
    ex, ey = _direction(constraint)
    return (lam1 * ex, lam1 * ey, 0.0, 0.0, 0.0, lam2)


def multipliers_to_wrench(lam: np.ndarray, constraint: LineConstraint) -> np.ndarray:
    """λ (2,) -> [Fx, Fy, Fz, Mx, My, Mz] (6,) in the sensor frame."""
    return np.array(wrench_components(float(lam[0]), float(lam[1]), constraint))


def wrench_to_multipliers(wrench: np.ndarray, constraint: LineConstraint) -> np.ndarray:
    """[Fx, Fy, Fz, Mx, My, Mz] (6,) -> λ (2,) for the controller (Fz, Mx, My are ignored)."""
    ex, ey = _direction(constraint)
    return np.array([(wrench[0] * ex + wrench[1] * ey) / (ex * ex + ey * ey), wrench[5]])

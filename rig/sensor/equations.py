"""Equations (15)-(26): six differential forces F1..F6 -> the wrench [Fx, Fy, Fz, Mx, My, Mz].

Pairs 1-3 sit on an equilateral triangle of side d1 and give Fx, My, Mz; pairs 4-6 on one of side d2
give Fy, Fz, Mx. The map is linear, so it is one 6x6 matrix; the simulated DAQ uses its inverse.
"""

from __future__ import annotations

import math

import numpy as np

WRENCH_AXES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
WRENCH_UNITS = ("N", "N", "N", "N·m", "N·m", "N·m")


def nominal_matrix(d1: float, d2: float) -> np.ndarray:
    """N such that wrench = N @ [F1, ..., F6], with F_i = F_iA - F_iB (eqs. 15-17, 21-23)."""
    s3 = math.sqrt(3.0)
    n = np.zeros((6, 6))
    n[0, 0:3] = (1.0, 1.0, 1.0)  # eq. (18): Fx = F1 + F2 + F3
    n[1, 3:6] = (-1.0, 0.5, 0.5)  # eq. (24): Fy = (F5 - F4 - (F4 - F6)) / 2
    n[2, 3:6] = (0.0, s3 / 2.0, -s3 / 2.0)  # eq. (25): Fz = sqrt(3) (F5 - F6) / 2
    n[3, 3:6] = -d2 / (2.0 * s3)  # eq. (26): Mx = -d2 (F4 + F5 + F6) / (2 sqrt(3))
    n[4, 0:3] = (2.0 * d1 / (2.0 * s3), -d1 / (2.0 * s3), -d1 / (2.0 * s3))  # eq. (19)
    n[5, 0:3] = (0.0, -d1 / 2.0, d1 / 2.0)  # eq. (20): Mz = d1 (F3 - F2) / 2
    return n


def axis_ranges(d1: float, d2: float, cell_range: float) -> np.ndarray:
    """Largest |wrench| per axis when every differential force spans +-cell_range (Table 1)."""
    return np.abs(nominal_matrix(d1, d2)).sum(axis=1) * cell_range

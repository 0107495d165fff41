"""Columns of a sample record looked up by name, so one reader works with records of any age.

A record written before a column existed (drive_fault1, heartbeat_age_daq, ...) simply lacks it; every
lookup here answers None for an absent column and the views show "n/a", never a wrong number.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

_JOINT = re.compile(r"q(\d+)$")


class Fields:
    """Column positions by name, and the joint count (the q1..qN columns)."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.n_joints = sum(1 for n in self.names if _JOINT.match(n))

    def __contains__(self, name: str) -> bool:
        return name in self.index

    def at(self, name: str) -> int | None:
        return self.index.get(name)

    def joint(self, prefix: str) -> list[int] | None:
        """Positions of prefix1..prefixN; None unless every joint has the column."""
        found = [self.index.get(f"{prefix}{i}") for i in range(1, self.n_joints + 1)]
        return None if not found or None in found else found  # type: ignore[return-value]

    def get(self, row: Sequence[float], name: str) -> float | None:
        i = self.index.get(name)
        return None if i is None else float(row[i])

    def joints(self, row: Sequence[float], prefix: str) -> list[float] | None:
        idx = self.joint(prefix)
        return None if idx is None else [float(row[i]) for i in idx]

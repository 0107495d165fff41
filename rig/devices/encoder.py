"""Quadrature encoder: wire counts -> joint angle, with the rollover of a narrow count unwrapped.

The wire carries only the low `bits` of the drive's count (24 in the catalogue); between two cycles a
joint moves far less than half that range, so the host extends it by the shortest signed difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rig.config.arm import EncoderConfig


@dataclass(frozen=True)
class EncoderScale:
    rad_per_count: float
    sign: int
    zero_offset: float

    @classmethod
    def from_config(cls, cfg: EncoderConfig) -> EncoderScale:
        return cls(2.0 * math.pi / cfg.counts_per_joint_rev, cfg.sign, cfg.zero_offset)

    def to_angle(self, counts: int) -> float:
        return self.sign * counts * self.rad_per_count + self.zero_offset

    def to_counts(self, angle: float) -> int:
        """Angle -> the nearest count below (a quadrature decoder counts edges; it does not round)."""
        return math.floor((angle - self.zero_offset) / (self.sign * self.rad_per_count) + 1e-9)


class Unwrapper:
    """Extends a `bits`-wide wrapping count to an unbounded integer."""

    def __init__(self, bits: int) -> None:
        self._mod = 1 << bits
        self._half = 1 << (bits - 1)
        self._last: int | None = None
        self._value = 0

    def reset(self) -> None:
        self._last = None

    def update(self, raw: int) -> int:
        raw %= self._mod
        if self._last is None:
            # First sample: read the raw field as two's complement so a small negative count stays negative.
            self._value = raw - self._mod if raw >= self._half else raw
        else:
            delta = (raw - self._last) % self._mod
            if delta >= self._half:
                delta -= self._mod
            self._value += delta
        self._last = raw
        return self._value


class JointEncoder:
    """One joint's encoder as the host reads it: a `bits`-wide wire count -> unwrapped count -> angle.

    `bits` is the width of the count field in the catalogue (pass it from there, not as a constant).
    """

    def __init__(self, cfg: EncoderConfig, bits: int) -> None:
        self.scale = EncoderScale.from_config(cfg)
        self.bits = bits
        self._unwrap = Unwrapper(bits)

    def reset(self) -> None:
        """Forget the last count: the next one is read as two's complement around zero (at activate)."""
        self._unwrap.reset()

    def update(self, raw: int) -> tuple[int, float]:
        """Wire count -> (unwrapped count, joint angle in rad)."""
        counts = self._unwrap.update(raw)
        scale = self.scale
        return counts, scale.sign * counts * scale.rad_per_count + scale.zero_offset  # EncoderScale.to_angle

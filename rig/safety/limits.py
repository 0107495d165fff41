"""The supervisor's limits resolved once from the config into SI arrays: the per-cycle checks only compare."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.config import RigConfig
from rig.config.root import force_limits


def _frozen(values: object) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Limits:
    joint_names: tuple[str, ...]
    q_low: np.ndarray  # (n,) rad
    q_high: np.ndarray  # (n,) rad
    dq_max: np.ndarray  # (n,) rad/s
    tau_max: np.ndarray  # (n,) N·m, the safety clamp
    wrench_max: np.ndarray  # (6,) N, N·m
    fx_max: float  # N, constraint force lambda_1 = Fx
    mz_max: float  # N·m, constraint moment lambda_2 = Mz
    tracking_max: float  # rad
    missing_cycles: int
    state_not_finite_cycles: int
    heartbeat_timeout: float  # s
    overrun_cycles: int
    overrun_window: tuple[int, int]  # (M, N): M late cycles among the last N
    frozen_cycles: int | None

    @classmethod
    def from_config(cls, cfg: RigConfig) -> Limits:
        s = cfg.safety
        return cls(
            joint_names=tuple(j.name for j in cfg.joints),
            q_low=_frozen([j.position_limits[0] for j in cfg.joints]),
            q_high=_frozen([j.position_limits[1] for j in cfg.joints]),
            dq_max=_frozen([j.velocity_limit for j in cfg.joints]),
            tau_max=_frozen(s.torque_limits),
            wrench_max=_frozen(force_limits(cfg)),
            fx_max=float(s.constraint_force_limits[0]),
            mz_max=float(s.constraint_force_limits[1]),
            tracking_max=s.tracking_error_limit,
            missing_cycles=s.missing_cycles,
            state_not_finite_cycles=s.state_not_finite_cycles,
            heartbeat_timeout=s.heartbeat_timeout_s,
            overrun_cycles=s.overrun_cycles,
            overrun_window=s.overrun_window,
            frozen_cycles=s.frozen_cycles,
        )

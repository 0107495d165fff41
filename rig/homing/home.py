"""rig home: zero the incremental encoders with the arm held still at a pose the tool knows.

The rig is activated sensor only (drives disabled, brakes on: nothing can move it but a hand), the counts
must stay steady over homing.still_window_s, and each joint's offset is the one that makes its count read
the known angle: zero_offset = q_known − sign · count · rad_per_count (the inverse of EncoderScale.to_angle).
The known pose must put the tip on the rule within homing.rule_tolerance_m (a jig's angles that do not
are refused with the numbers). The offsets and the nodes' boot counts go to homing.zero_file.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np

from rig.config import ConfigError, RigConfig
from rig.devices.encoder import EncoderScale
from rig.errors import RigError
from rig.model.constraint import LineConstraint
from rig.model.rule_pose import pose_at, where_is

from .still import wait_still
from .zerofile import ZeroFile, write_zero


class OffRule(RigError):
    """The pose to home at does not put the tip on the rule."""


@dataclass(frozen=True)
class Homed:
    zero: ZeroFile
    path: str
    counts: tuple[int, ...]
    off_rule_m: float


def known_pose(cfg: RigConfig, at: str | tuple[float, ...]) -> tuple[np.ndarray, str]:
    """(q rad, how it was named) of `at`: "start", "end", or a jig's joint angles in degrees."""
    if isinstance(at, str):
        return pose_at(cfg, at), at
    if len(at) != cfg.n_joints:
        raise ConfigError(f"--at-deg: {len(at)} angles, the rig has {cfg.n_joints} joints")
    return np.radians(np.asarray(at, dtype=float)), "deg " + ",".join(f"{v:g}" for v in at)


def check_on_rule(cfg: RigConfig, q: np.ndarray) -> float:
    """The tip's distance from the rule at q, m; OffRule with the numbers when beyond the tolerance.
    In free space (task.constraint null) there is no rule to check against: NaN."""
    if cfg.task.constraint is None:
        return math.nan
    con = LineConstraint.from_config(cfg)
    s, off, angle = where_is(cfg, q, con)
    tol = cfg.homing.rule_tolerance_m
    if abs(off) > tol:
        raise OffRule(f"homing at q = {np.round(np.degrees(q), 3).tolist()} deg: the tip would be "
                      f"{off * 1e3:.2f} mm off the rule (at most {tol * 1e3:.2f} mm, "
                      f"homing.rule_tolerance_m), {s * 1e3:.1f} mm along it; check the jig's angles")
    return off


def offsets_for(cfg: RigConfig, q: np.ndarray, counts: np.ndarray) -> dict[str, float]:
    """Each joint's encoder.zero_offset_deg that makes its count read q."""
    out = {}
    for j, qi, c in zip(cfg.joints, q, counts, strict=True):
        e = EncoderScale.from_config(j.encoder)
        out[j.name] = math.degrees(float(qi) - e.sign * int(c) * e.rad_per_count)
    return out


def home(cfg: RigConfig, at: str | tuple[float, ...], *, backend: str = "rig",
         seed: int | None = None) -> Homed:
    """Home the rig of `cfg` at `at` and write homing.zero_file; the rig in its safe state on every exit."""
    if cfg.homing.zero_file is None:
        raise ConfigError("homing.zero_file: not set; name the file rig home writes in the config")
    q, named = known_pose(cfg, at)
    off = check_on_rule(cfg, q)  # before anything is opened: a wrong jig is refused at once
    from rig.experiment.backend import open_backend
    from rig.hal import Rig

    h = cfg.homing
    names = [j.name for j in cfg.joints]
    with contextlib.ExitStack() as stack:
        be = stack.enter_context(open_backend(cfg, backend, seed=cfg.seed if seed is None else seed))
        rig = stack.enter_context(Rig(be.cfg, be.transport, clock=be.clock))
        rig.configure()
        rig.activate(drives=False)  # sensor only: drives disabled, brakes on

        def read() -> tuple[float, np.ndarray | None]:
            state = rig.cycle()
            if any("ENC_STATE" in m for m in state.missing):
                return state.t, None  # a frame missed this cycle's deadline: the next one will do
            return state.t, np.asarray(state.counts)

        counts = wait_still(read, names, h.still_window_s, h.still_counts, h.still_timeout_s)
        boots = rig.boots()
        rig.deactivate()
    unknown = [n for n, b in boots.items() if b is None]
    if unknown:
        raise RigError(f"rig home: no boot count in the heartbeats of {', '.join(unknown)} (HEARTBEAT.boot)")
    zero = ZeroFile(offsets_for(cfg, q, counts), {n: int(b) for n, b in boots.items()},
                    tuple(float(v) for v in np.degrees(q)), named)
    write_zero(h.zero_file, zero)
    return Homed(zero, h.zero_file, tuple(int(c) for c in counts), off)

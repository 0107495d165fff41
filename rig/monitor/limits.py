"""The limits a run is held to, read from its meta.yaml (the resolved config it ran with).

Read key by key from the saved mapping rather than re-validated as a RigConfig, so a folder written by
an older or newer version still shows what it holds; a key that is absent is None and shown as "n/a".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rig.sensor.equations import WRENCH_AXES

WRENCH = WRENCH_AXES  # the one definition; rig.monitor.view reads it here


@dataclass(frozen=True)
class Limits:
    joint_names: tuple[str, ...]
    joint_nodes: tuple[int, ...]  # joints[i].node_id
    daq_node: int | None  # sensor.node_id
    torque_clamp: tuple[float, ...] | None  # safety.torque_limits, N·m
    torque_drive: tuple[float, ...] | None  # joints[i].motor.torque_limit, N·m
    tracking_error: float | None  # rad (safety.tracking_error_limit_deg)
    velocity: tuple[float, ...] | None  # joints[i].velocity_limit, rad/s
    wrench_range: tuple[float, ...] | None  # the sensor's full scale per axis (Table 1)
    wrench_trip: tuple[float, ...] | None  # the supervisor's per-axis limit
    constraint_trip: tuple[float, float] | None  # |[Fx, Mz]| limits
    lambda_d: tuple[float, float] | None  # task.force_reference
    heartbeat_timeout: float | None  # s
    rate_hz: float | None
    bitrate: float | None  # bit/s of a CAN bus

    def node_kinds(self) -> dict[int, str]:
        """Node id -> JOINT or DAQ, as the config names them (the bus view's kind column)."""
        kinds = {n: "JOINT" for n in self.joint_nodes}
        if self.daq_node is not None:
            kinds[int(self.daq_node)] = "DAQ"
        return kinds


def _get(tree: Mapping[str, Any] | None, *path: str) -> Any:
    node: Any = tree
    for key in path:
        if not isinstance(node, Mapping) or key not in node:
            return None
        node = node[key]
    return node


def _floats(values: Any) -> tuple[float, ...] | None:
    try:
        return tuple(float(v) for v in values)
    except (TypeError, ValueError):
        return None


def limits_from_config(config: Mapping[str, Any] | None) -> Limits:
    joints = _get(config, "joints") or []
    names = tuple(str(j.get("name", f"joint{i + 1}")) for i, j in enumerate(joints) if isinstance(j, Mapping))
    drive = _floats(_get(j, "motor", "torque_limit") for j in joints) if joints else None
    velocity = _floats(_get(j, "velocity_limit") for j in joints) if joints else None
    safety = _get(config, "safety")
    sensor = _get(config, "sensor")
    ranges = trip = None
    try:
        from rig.sensor.equations import axis_ranges

        ranges = tuple(float(r) for r in axis_ranges(float(sensor["d1"]), float(sensor["d2"]),
                                                     float(sensor["cell_range"])))
    except (TypeError, KeyError, ValueError):
        pass
    explicit = _floats(_get(safety, "force_limits")) if _get(safety, "force_limits") is not None else None
    fraction = _get(safety, "force_fraction")
    if explicit is not None:
        trip = explicit
    elif ranges is not None and fraction is not None:
        trip = tuple(float(fraction) * r for r in ranges)
    err_deg = _get(safety, "tracking_error_limit_deg")
    bus_kind = _get(config, "bus", "kind")
    bitrate = _get(config, "bus", "can", "bitrate") if bus_kind in (None, "can") else None
    constraint = _floats(_get(safety, "constraint_force_limits") or ())
    lam_d = _floats(_get(config, "task", "force_reference") or ())
    return Limits(
        joint_names=names,
        joint_nodes=tuple(int(j["node_id"]) for j in joints if isinstance(j, Mapping) and "node_id" in j),
        daq_node=_get(sensor, "node_id"),
        torque_clamp=_floats(_get(safety, "torque_limits") or ()) or None,
        torque_drive=drive,
        tracking_error=math.radians(float(err_deg)) if err_deg is not None else None,
        velocity=velocity,
        wrench_range=ranges,
        wrench_trip=trip,
        constraint_trip=constraint if constraint and len(constraint) == 2 else None,  # type: ignore[arg-type]
        lambda_d=lam_d if lam_d and len(lam_d) == 2 else None,  # type: ignore[arg-type]
        heartbeat_timeout=_get(safety, "heartbeat_timeout_s"),
        rate_hz=_get(config, "timing", "rate_hz"),
        bitrate=float(bitrate) if bitrate is not None else None,
    )

"""The run's topics, built from a sample row: Foxglove's standard schemas where one fits, else JSON.

Shared by the MCAP export and the live Foxglove server, so a recording and a live view show the same
topics with the same fields. Rows are read by column name (rig.monitor.fields): a topic whose columns a
record lacks is left out. Standard topics (foxglove.JointStates, FrameTransforms, SceneUpdate; built in
rig.export.scene) go through the SDK's typed channels (protobuf); the rest are the loop's own numbers,
JSON under a JSON schema, where a non-finite value is null. Every message carries its time (`ns`: the
run's own time t in ns, as the log time); the JSON ones also `cycle` and `t` (s). docs/foxglove.md lists
the topics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rig.monitor.fields import Fields
from rig.sensor.equations import WRENCH_AXES

from . import scene
from .scene import ArmGeometry

_TIME = {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0},
                                                            "nsec": {"type": "integer", "minimum": 0}}}
_NUM = {"type": ["number", "null"]}
_NUMS = {"type": "array", "items": _NUM}
_VEC3 = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}}

JOINT_STATES, REFERENCE_STATES, TRUE_STATES = "/joint_states", "/joint_states/reference", "/joint_states/true"
TF_TOPIC, SCENE_TOPIC = "/tf", "/scene"
ROBOT_DESCRIPTION = "/robot_description"
# The URDF as a message the 3D panel's URDF layer reads from a topic (source "topic"): ROS's std_msgs/String.
STRING_SCHEMA: dict[str, Any] = {"type": "object", "title": "std_msgs/String",
                                 "description": "The URDF of the arm (rig urdf)",
                                 "properties": {"data": {"type": "string"}}}


def _schema(title: str, description: str, **props: Any) -> dict[str, Any]:
    return {"type": "object", "title": title, "description": description,
            "properties": {"timestamp": _TIME, "cycle": {"type": "integer"}, "t": _NUM, **props}}


CAN_SCHEMA: dict[str, Any] = {
    "type": "object", "title": "uarm.CanFrame",
    "description": "One CAN frame of bus.log, with its decoding by the rig's catalogue when it has one",
    "properties": {
        "timestamp": _TIME, "id": {"type": "integer"}, "dlc": {"type": "integer"},
        "data": {"type": "array", "items": {"type": "integer", "minimum": 0, "maximum": 255}},
        "is_rx": {"type": "boolean"}, "is_error": {"type": "boolean"}, "channel": {"type": "string"},
        "message": {"type": "string", "description": "catalogue message name, empty when unknown"},
        "node": {"type": ["integer", "null"]},
        "signals": {"type": "object", "description": "decoded fields in SI units; enums by name"},
        "bus_time": {**_TIME, "description": "the frame's own time in bus.log (timestamp is the run's)"},
    },
}
LOG_INFO, LOG_ERROR, LOG_FATAL = 2, 4, 5


def stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class Topic:
    """One topic: `build(row, ns)` is its message at log time ns. A standard topic's `schema` is the SDK's
    channel class (build returns its message); a JSON one's is (schema name, JSON schema) (build: a dict)."""

    name: str
    schema_name: str
    build: Callable[[Sequence[float], int], Any]
    channel: type | None = None  # foxglove.channels.*Channel for a standard schema
    schema: dict[str, Any] | None = None  # the JSON schema otherwise


class RowTopics:
    """The per-cycle topics of a record with these columns; the 3D ones need the arm's geometry, the true
    state only a simulated run has (`simulated`)."""

    def __init__(self, columns: Sequence[str], joint_names: Sequence[str] = (),
                 geometry: ArmGeometry | None = None, simulated: bool = False) -> None:
        from foxglove import channels as fc

        f = self.fields = Fields(columns)
        n = f.n_joints
        names = list(joint_names)[:n] + [f"joint{i}" for i in range(len(joint_names) + 1, n + 1)]
        self.joint_names = names
        i_cycle, i_t = f.at("cycle"), f.at("t")

        def base(row: Sequence[float], ns: int) -> dict[str, Any]:
            return {"timestamp": stamp(ns), "cycle": int(row[i_cycle]) if i_cycle is not None else None,
                    "t": _finite(row[i_t]) if i_t is not None else None}

        def vec(prefix: str) -> Callable[[Sequence[float]], list[float] | None]:
            idx = f.joint(prefix)
            if idx is None:
                return lambda row: None
            return lambda row: [row[i] for i in idx]

        def nums(get: Callable[[Sequence[float]], list[float] | None]) -> Callable[..., list | None]:
            return lambda row: None if (v := get(row)) is None else [_finite(x) for x in v]

        def scalar(name: str) -> Callable[[Sequence[float]], float | None]:
            i = f.at(name)
            return (lambda row: None) if i is None else (lambda row: _finite(row[i]))

        def states(name: str, pos: str, vel: str, eff: str | None) -> Topic:
            p, v, e = vec(pos), vec(vel), vec(eff) if eff else (lambda row: None)
            return Topic(name, "foxglove.JointStates",
                         lambda row, ns: scene.joint_states(ns, names, p(row), v(row), e(row)),
                         channel=fc.JointStatesChannel)

        topics: list[Topic] = []
        q = vec("q")
        if f.joint("q"):
            topics.append(states(JOINT_STATES, "q", "dq", "tau"))
        if f.joint("qd"):
            topics.append(states(REFERENCE_STATES, "qd", "dqd", None))
        if simulated and f.joint("q_true"):
            topics.append(states(TRUE_STATES, "q_true", "dq_true", None))
        if geometry is not None and f.joint("q") and len(geometry.lengths) == n:
            topics.append(Topic(TF_TOPIC, "foxglove.FrameTransforms",
                                lambda row, ns: scene.frame_transforms(ns, geometry, q(row)),
                                channel=fc.FrameTransformsChannel))
        has_wrench = all(a in f for a in WRENCH_AXES)
        w_at = [f.at(a) for a in WRENCH_AXES]
        truth_at = [f.at(f"{a}_true") for a in WRENCH_AXES]
        has_truth = simulated and None not in truth_at
        if geometry is not None and geometry.rule is not None:
            def scene_of(row: Sequence[float], ns: int) -> Any:
                wrench = [row[i] for i in w_at] if has_wrench else None  # type: ignore[index]
                truth = [row[i] for i in truth_at] if has_truth else None  # type: ignore[index]
                return scene.scene_update(ns, geometry, wrench, truth)

            topics.append(Topic(SCENE_TOPIC, "foxglove.SceneUpdate", scene_of, channel=fc.SceneUpdateChannel))

        def json_topic(name: str, title: str, description: str, build: Callable, **props: Any) -> None:
            topics.append(Topic(name, title, lambda row, ns: {**base(row, ns), **build(row)},
                                schema=_schema(title, description, **props)))

        qd, tau, tau_d = vec("qd"), nums(vec("tau")), nums(vec("tau_d"))
        if f.joint("tau"):
            json_topic("/torque", "uarm.JointTorque", "Commanded torque (N·m) and, in simulation, the "
                       "disturbance torque tau_d (N·m) of Fig. 9",
                       lambda row: {"command": tau(row), "disturbance": tau_d(row)},
                       command=_NUMS, disturbance=_NUMS)
        if f.joint("q") and f.joint("qd"):
            json_topic("/tracking", "uarm.Tracking", "The tracking error q - qd (rad), and q and qd in "
                       "degrees as Fig. 12 draws them",
                       lambda row: {"error": _diff(q(row), qd(row)), "q_deg": _degrees(q(row)),
                                    "qd_deg": _degrees(qd(row))},
                       error=_NUMS, q_deg=_NUMS, qd_deg=_NUMS)
        if has_wrench:
            valid = scalar("wrench_valid")

            def xyz(row: Sequence[float], at: list) -> tuple[dict, dict]:
                fx, fy, fz, mx, my, mz = (_finite(row[i]) for i in at)
                return {"x": fx, "y": fy, "z": fz}, {"x": mx, "y": my, "z": mz}

            def wrench(row: Sequence[float]) -> dict[str, Any]:
                force, torque = xyz(row, w_at)
                msg: dict[str, Any] = {"force": force, "torque": torque, "valid": valid(row)}
                if has_truth:
                    tforce, ttorque = xyz(row, truth_at)
                    msg["true"] = {"force": tforce, "torque": ttorque}
                return msg

            json_topic("/wrench", "uarm.Wrench", "The sensor's wrench in the sensor frame: force (N) and "
                       "moment (N·m); Fx and Mz are λ of Fig. 11", wrench, force=_VEC3, torque=_VEC3,
                       valid=_NUM, true={"type": "object", "description": "simulation only: the true wrench"})
        lam = [scalar(f"lambda{k}") for k in (1, 2)]
        lam_c = [scalar(f"lambda_c{k}") for k in (1, 2)]
        lam_t = [scalar(f"lambda_true{k}") for k in (1, 2)]
        if "lambda1" in f:
            json_topic("/constraint_force", "uarm.ConstraintForce", "λ of eq. (4) as measured, λc the "
                       "controller's, and in simulation the true one",
                       lambda row: {"measured": [g(row) for g in lam], "controller": [g(row) for g in lam_c],
                                    "true": [g(row) for g in lam_t]},
                       measured=_NUMS, controller=_NUMS, true=_NUMS)
        loop_cols = [c for c in ("compute_us", "late_us", "missing", "stale", "overrun", "theta_norm", "x1",
                                 "x2", "bus_errors", "heartbeat_age_daq", "phase") if c in f]
        loop_get = [(c, scalar(c)) for c in loop_cols]
        if loop_get:
            json_topic("/loop", "uarm.Loop", "The cycle's own numbers: host compute time (µs), frames "
                       "missing and stale, overrun flag, ||Theta||, x1 and x2 of eq. (7), phase (0 the "
                       "experiment, 1 the approach to its start, 2 the hold there)",
                       lambda row: {c: g(row) for c, g in loop_get}, **{c: _NUM for c in loop_cols})
        drive_cols = [p for p in ("drive_enabled", "drive_brake", "drive_fault", "drive_watchdog",
                                  "heartbeat_age") if f.joint(p)]
        drive_get = [(p.removeprefix("drive_"), nums(vec(p))) for p in drive_cols]
        if drive_get:
            json_topic("/drives", "uarm.Drives", "Per joint: drive flags (1/0) and heartbeat age (s)",
                       lambda row: {k: g(row) for k, g in drive_get}, **{k: _NUMS for k, _ in drive_get})
        self.topics = topics


def _diff(a: list[float] | None, b: list[float] | None) -> list[float | None] | None:
    if a is None or b is None:
        return None
    return [_finite(x - y) for x, y in zip(a, b, strict=True)]


def _degrees(a: list[float] | None) -> list[float | None] | None:
    return None if a is None else [_finite(math.degrees(x)) for x in a]


def stop_level(stop: dict[str, Any]) -> int:
    """stop.json's level as a foxglove.Log: info for a completed run, fatal for a trip."""
    return LOG_INFO if stop.get("ok") else LOG_FATAL


def stop_message(stop: dict[str, Any]) -> str:
    return str(stop.get("message") or stop.get("reason") or "")

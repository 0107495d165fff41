"""The run as named topics with JSON schemas: one message shape per topic, built from a sample row.

Shared by the MCAP export and the live Foxglove server, so a recording and a live view show the same
topics with the same fields. Rows are read by column name (rig.monitor.fields): a topic whose columns a
record lacks is left out, a field whose column is absent is null. JSON has no NaN: a non-finite value is
null. Times are Foxglove's {sec, nsec}; `t` is the run's own time in seconds and `cycle` the cycle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rig.monitor.fields import Fields

WRENCH = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")

_TIME = {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0},
                                                            "nsec": {"type": "integer", "minimum": 0}}}
_NUM = {"type": ["number", "null"]}
_NUMS = {"type": "array", "items": _NUM}
_VEC3 = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}}


def _schema(title: str, description: str, **props: Any) -> dict[str, Any]:
    return {"type": "object", "title": title, "description": description,
            "properties": {"timestamp": _TIME, "cycle": {"type": "integer"}, "t": _NUM, **props}}


# foxglove.Log, the well-known schema Foxglove's Log panel reads; levels as in Foxglove's LogLevel.
LOG_SCHEMA: dict[str, Any] = {
    "type": "object", "title": "foxglove.Log", "description": "A log message",
    "properties": {
        "timestamp": _TIME,
        "level": {"type": "integer", "description": "0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal",
                  "oneOf": [{"const": v, "title": n} for v, n in
                            enumerate(("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"))]},
        "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
}
LOG_INFO, LOG_ERROR, LOG_FATAL = 2, 4, 5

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
    },
}


_QUAT = {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"},
                                          "z": {"type": "number"}, "w": {"type": "number"}}}
# foxglove.FrameTransforms, the well-known schema Foxglove's 3D panel places frames with.
TF_SCHEMA: dict[str, Any] = {
    "type": "object", "title": "foxglove.FrameTransforms",
    "description": "An array of FrameTransform messages",
    "properties": {"transforms": {"type": "array", "items": {
        "type": "object", "title": "foxglove.FrameTransform",
        "properties": {"timestamp": _TIME, "parent_frame_id": {"type": "string"},
                       "child_frame_id": {"type": "string"}, "translation": _VEC3, "rotation": _QUAT}}}},
}


def stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class Topic:
    name: str
    schema_name: str
    schema: dict[str, Any]
    build: Callable[[Sequence[float]], dict[str, Any]]  # row -> message (timestamp added by the caller)
    stamped: bool = False  # the message carries its timestamps inside (foxglove.FrameTransforms)


class RowTopics:
    """The per-cycle topics of a record with these columns."""

    def __init__(self, columns: Sequence[str], joint_names: Sequence[str] = (),
                 link_lengths: Sequence[float] = ()) -> None:
        f = self.fields = Fields(columns)
        n = f.n_joints
        names = list(joint_names)[:n] + [f"joint{i}" for i in range(len(joint_names) + 1, n + 1)]
        self.joint_names = names
        i_cycle, i_t = f.at("cycle"), f.at("t")

        def base(row: Sequence[float]) -> dict[str, Any]:
            return {"cycle": int(row[i_cycle]) if i_cycle is not None else None,
                    "t": _finite(row[i_t]) if i_t is not None else None}

        def vec(prefix: str) -> Callable[[Sequence[float]], list[float | None] | None]:
            idx = f.joint(prefix)
            if idx is None:
                return lambda row: None
            return lambda row: [_finite(row[i]) for i in idx]

        def scalar(name: str) -> Callable[[Sequence[float]], float | None]:
            i = f.at(name)
            return (lambda row: None) if i is None else (lambda row: _finite(row[i]))

        topics: list[Topic] = []
        q, dq, tau = vec("q"), vec("dq"), vec("tau")
        if f.joint("q"):
            topics.append(Topic(
                "/joint_states", "uarm.JointState",
                _schema("uarm.JointState", "Measured joint angles (rad), estimated rates (rad/s) and "
                        "commanded torques (N·m), like a ROS JointState",
                        name={"type": "array", "items": {"type": "string"}}, position=_NUMS, velocity=_NUMS,
                        effort=_NUMS),
                lambda row: {**base(row), "name": names, "position": q(row), "velocity": dq(row),
                             "effort": tau(row)}))
        qd, dqd = vec("qd"), vec("dqd")
        if f.joint("qd"):
            topics.append(Topic(
                "/reference", "uarm.JointReference",
                _schema("uarm.JointReference", "The reference qd, dqd (rad, rad/s), the tracking error "
                        "q - qd (rad), and q and qd in degrees as Fig. 12 draws them", position=_NUMS,
                        velocity=_NUMS, error=_NUMS, q_deg=_NUMS, qd_deg=_NUMS),
                lambda row: {**base(row), "position": qd(row), "velocity": dqd(row),
                             "error": _diff(q(row), qd(row)), "q_deg": _degrees(q(row)),
                             "qd_deg": _degrees(qd(row))}))
        tau_d = vec("tau_d")
        if f.joint("tau"):
            topics.append(Topic(
                "/torque", "uarm.JointTorque",
                _schema("uarm.JointTorque", "Commanded torque (N·m) and, in simulation, the disturbance "
                        "torque tau_d (N·m) of Fig. 9", command=_NUMS, disturbance=_NUMS),
                lambda row: {**base(row), "command": tau(row), "disturbance": tau_d(row)}))
        if all(a in f for a in WRENCH):
            w = [f.at(a) for a in WRENCH]
            valid = scalar("wrench_valid")
            truth = [f.at(f"{a}_true") for a in WRENCH]
            has_truth = None not in truth

            def wrench(row: Sequence[float]) -> dict[str, Any]:
                fx, fy, fz, mx, my, mz = (_finite(row[i]) for i in w)  # type: ignore[index]
                msg = {**base(row), "force": {"x": fx, "y": fy, "z": fz},
                       "torque": {"x": mx, "y": my, "z": mz}, "valid": valid(row)}
                if has_truth:
                    tfx, tfy, tfz, tmx, tmy, tmz = (_finite(row[i]) for i in truth)  # type: ignore[index]
                    msg["true"] = {"force": {"x": tfx, "y": tfy, "z": tfz}, "torque": {"x": tmx, "y": tmy,
                                                                                       "z": tmz}}
                return msg

            topics.append(Topic(
                "/wrench", "uarm.Wrench",
                _schema("uarm.Wrench", "The sensor's wrench: force (N) and moment (N·m); Fx and Mz are λ "
                        "of Fig. 11", force=_VEC3, torque=_VEC3, valid=_NUM,
                        true={"type": "object", "description": "simulation only: the true wrench"}),
                wrench))
        lam = [scalar(f"lambda{k}") for k in (1, 2)]
        lam_c = [scalar(f"lambda_c{k}") for k in (1, 2)]
        lam_t = [scalar(f"lambda_true{k}") for k in (1, 2)]
        if "lambda1" in f:
            topics.append(Topic(
                "/constraint_force", "uarm.ConstraintForce",
                _schema("uarm.ConstraintForce", "λ of eq. (4) as measured, λc the controller's, and in "
                        "simulation the true one", measured=_NUMS, controller=_NUMS, true=_NUMS),
                lambda row: {**base(row), "measured": [g(row) for g in lam],
                             "controller": [g(row) for g in lam_c], "true": [g(row) for g in lam_t]}))
        loop_cols = [c for c in ("compute_us", "late_us", "missing", "stale", "overrun", "theta_norm", "x1",
                                 "x2", "bus_errors", "heartbeat_age_daq") if c in f]
        loop_get = [(c, scalar(c)) for c in loop_cols]
        if loop_get:
            topics.append(Topic(
                "/loop", "uarm.Loop",
                _schema("uarm.Loop", "The cycle's own numbers: host compute time (µs), frames missing and "
                        "stale, overrun flag, ||Theta||, x1 and x2 of eq. (7)",
                        **{c: _NUM for c in loop_cols}),
                lambda row: {**base(row), **{c: g(row) for c, g in loop_get}}))
        drive_cols = [p for p in ("drive_enabled", "drive_brake", "drive_fault", "drive_watchdog",
                                  "heartbeat_age") if f.joint(p)]
        drive_get = [(p.removeprefix("drive_"), vec(p)) for p in drive_cols]
        if drive_get:
            topics.append(Topic(
                "/drives", "uarm.Drives",
                _schema("uarm.Drives", "Per joint: drive flags (1/0) and heartbeat age (s)",
                        **{k: _NUMS for k, _ in drive_get}),
                lambda row: {**base(row), **{k: g(row) for k, g in drive_get}}))
        if f.joint("q") and len(link_lengths) == n:
            topics.append(_frames(q, [float(v) for v in link_lengths]))
        self.topics = topics


def _frames(q: Callable[[Sequence[float]], list[float | None] | None], lengths: list[float]) -> Topic:
    """/tf: base -> link1 -> ... -> tool, each joint a rotation about z after its link's length along x
    (the planar arm's kinematics), for Foxglove's 3D panel."""
    chain = ["base", *(f"link{i}" for i in range(1, len(lengths) + 1)), "tool"]

    def build(row: Sequence[float]) -> dict[str, Any]:
        angles = q(row) or []
        transforms = []
        for i, (parent, child) in enumerate(zip(chain, chain[1:], strict=False)):
            x = lengths[i - 1] if i > 0 else 0.0
            theta = angles[i] if i < len(angles) and angles[i] is not None else 0.0
            transforms.append({"parent_frame_id": parent, "child_frame_id": child,
                               "translation": {"x": x, "y": 0.0, "z": 0.0},
                               "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2),
                                            "w": math.cos(theta / 2)}})
        return {"transforms": transforms}

    return Topic("/tf", "foxglove.FrameTransforms", TF_SCHEMA, build, stamped=True)


def with_stamp(topic: Topic, msg: dict[str, Any], ns: int) -> dict[str, Any]:
    """The message with its time: a top-level timestamp, or one on each transform of /tf."""
    ts = stamp(ns)
    if topic.stamped:
        for tf in msg["transforms"]:
            tf["timestamp"] = ts
        return msg
    return {"timestamp": ts, **msg}


def _diff(a: list[float | None] | None, b: list[float | None] | None) -> list[float | None] | None:
    if a is None or b is None:
        return None
    return [x - y if x is not None and y is not None else None for x, y in zip(a, b, strict=True)]


def _degrees(a: list[float | None] | None) -> list[float | None] | None:
    return None if a is None else [None if x is None else math.degrees(x) for x in a]


def stop_log(stop: dict[str, Any], ns: int) -> dict[str, Any]:
    """stop.json as a foxglove.Log: info for a completed run, fatal for a trip."""
    ok = bool(stop.get("ok"))
    return {"timestamp": stamp(ns), "level": LOG_INFO if ok else LOG_FATAL,
            "message": str(stop.get("message") or stop.get("reason") or ""), "name": "supervisor",
            "file": "stop.json", "line": 0}

"""The arm in Foxglove's standard schemas: joint states, the frames of every link, the rule and the wrench.

Frame ids are the URDF's link names (rig.export.urdf), so the 3D panel places the URDF's links on /tf:
base -> link1 -> ... -> linkN (each joint a rotation about z after the previous link's length along x),
linkN -> sensor (at the tip, x along the last link) and base -> rule (fixed). The scene (foxglove.SceneUpdate)
draws the rule, and at the sensor the measured force and moment as arrows (and in simulation the true
contact force): FORCE_SCALE and MOMENT_SCALE give the arrows' lengths. Non-finite numbers are left out
(a missing JointState field, no arrow), never sent as NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from foxglove import messages as fm

from rig.config import RigConfig

from .urdf import BASE, RULE, SENSOR, link_name, rule_pose

FORCE_SCALE = 0.01  # m of arrow per N: the paper's |Fx| of ~10 N is 0.1 m, a tenth of the arm's reach
MOMENT_SCALE = 0.5  # m of arrow per N·m: Mz of 0.2 N·m is 0.1 m
MIN_ARROW = 1e-4  # m: a shorter arrow (a force under 0.01 N) is not drawn
_SHAFT, _HEAD = 0.006, 0.014  # m: arrow shaft and head diameter
_RULE_SECTION = (0.01, 0.03)  # m: the rule drawn as a bar this wide and tall (as in the URDF)
_COLORS = {"force": (0.85, 0.15, 0.15, 1.0), "moment": (0.15, 0.35, 0.9, 1.0),
           "force_true": (0.5, 0.5, 0.5, 0.6), "rule": (0.6, 0.6, 0.6, 1.0)}


@dataclass(frozen=True)
class ArmGeometry:
    """What the frames and the scene need of the config."""

    joint_names: tuple[str, ...]
    lengths: tuple[float, ...]
    rule: tuple[float, float, float, float] | None  # x, y, yaw, length (rig.export.urdf.rule_pose)

    @classmethod
    def from_config(cls, cfg: RigConfig) -> ArmGeometry:
        return cls(tuple(j.name for j in cfg.joints), tuple(lk.length for lk in cfg.arm.links),
                   rule_pose(cfg))


def timestamp(ns: int) -> fm.Timestamp:
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def _opt(v: float | None) -> float | None:
    return v if v is not None and math.isfinite(v) else None


def joint_states(ns: int, names: Sequence[str], position: Sequence[float] | None,
                 velocity: Sequence[float] | None = None, effort: Sequence[float] | None = None
                 ) -> fm.JointStates:
    """foxglove.JointStates: one JointState per joint; a field the record lacks (or NaN) is absent."""
    joints = []
    for i, name in enumerate(names):
        joints.append(fm.JointState(
            name=name, position=_opt(position[i]) if position is not None else None,
            velocity=_opt(velocity[i]) if velocity is not None else None,
            effort=_opt(effort[i]) if effort is not None else None))
    return fm.JointStates(timestamp=timestamp(ns), joints=joints)


def _about_z(theta: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def frame_transforms(ns: int, geo: ArmGeometry, q: Sequence[float]) -> fm.FrameTransforms:
    """foxglove.FrameTransforms of every link, the sensor and the rule at joint angles q (rad)."""
    ts = timestamp(ns)
    tfs = []
    parent, x = BASE, 0.0
    for i, angle in enumerate(q, start=1):
        theta = angle if math.isfinite(angle) else 0.0  # no reading yet: drawn at zero
        tfs.append(fm.FrameTransform(timestamp=ts, parent_frame_id=parent, child_frame_id=link_name(i),
                                     translation=fm.Vector3(x=x, y=0.0, z=0.0), rotation=_about_z(theta)))
        parent, x = link_name(i), geo.lengths[i - 1]
    tfs.append(fm.FrameTransform(timestamp=ts, parent_frame_id=parent, child_frame_id=SENSOR,
                                 translation=fm.Vector3(x=x, y=0.0, z=0.0), rotation=_about_z(0.0)))
    if geo.rule is None:
        return fm.FrameTransforms(transforms=tfs)
    rx, ry, yaw, _ = geo.rule
    tfs.append(fm.FrameTransform(timestamp=ts, parent_frame_id=BASE, child_frame_id=RULE,
                                 translation=fm.Vector3(x=rx, y=ry, z=0.0), rotation=_about_z(yaw)))
    return fm.FrameTransforms(transforms=tfs)


def _pose(orientation: fm.Quaternion) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=0.0, y=0.0, z=0.0), orientation=orientation)


def _color(name: str) -> fm.Color:
    r, g, b, a = _COLORS[name]
    return fm.Color(r=r, g=g, b=b, a=a)


def _x_to(vx: float, vy: float, vz: float) -> fm.Quaternion:
    """The rotation taking +x (an arrow's direction) onto the unit vector v."""
    # half-way quaternion: axis x × v, angle between; v = -x turns about z
    w = 1.0 + vx
    if w < 1e-9:
        return fm.Quaternion(x=0.0, y=0.0, z=1.0, w=0.0)
    qy, qz = -vz, vy
    norm = math.sqrt(w * w + qy * qy + qz * qz)
    return fm.Quaternion(x=0.0, y=qy / norm, z=qz / norm, w=w / norm)


def arrow(name: str, vector: Sequence[float], scale: float,
          shaft: float = _SHAFT) -> fm.ArrowPrimitive | None:
    """An arrow from the frame's origin along `vector`, `scale` m per unit; None when too short or NaN."""
    if not all(math.isfinite(v) for v in vector):
        return None
    length = math.sqrt(sum(v * v for v in vector)) * scale
    if length < MIN_ARROW:
        return None
    vx, vy, vz = (v * scale / length for v in vector)
    head = min(0.3 * length, 0.03)
    return fm.ArrowPrimitive(pose=_pose(_x_to(vx, vy, vz)),
                             shaft_length=length - head, shaft_diameter=shaft, head_length=head,
                             head_diameter=shaft * _HEAD / _SHAFT, color=_color(name))


def scene_update(ns: int, geo: ArmGeometry, wrench: Sequence[float] | None,
                 wrench_true: Sequence[float] | None = None) -> fm.SceneUpdate:
    """foxglove.SceneUpdate: the rule (frame `rule`) and the wrench's arrows at the sensor (frame `sensor`).

    wrench is (Fx, Fy, Fz, Mx, My, Mz) in N and N·m in the sensor frame; the moment's arrow is the moment
    vector (right-hand rule), the force's is the force on the arm."""
    ts = timestamp(ns)
    length = geo.rule[3] if geo.rule is not None else 0.0
    w, h = _RULE_SECTION
    entities = [fm.SceneEntity(
        timestamp=ts, frame_id=RULE, id="rule", frame_locked=True,
        cubes=[fm.CubePrimitive(pose=_pose(_about_z(0.0)), size=fm.Vector3(x=length, y=w, z=h),
                                color=_color("rule"))])]
    arrows = []
    if wrench is not None:
        arrows += [("force", arrow("force", wrench[:3], FORCE_SCALE)),
                   ("moment", arrow("moment", wrench[3:], MOMENT_SCALE))]
    if wrench_true is not None:
        arrows.append(("force_true", arrow("force_true", wrench_true[:3], FORCE_SCALE, shaft=_SHAFT / 2)))
    for name, prim in arrows:
        # an entity a cycle per arrow, empty when there is nothing to draw: it replaces the last one
        entities.append(fm.SceneEntity(timestamp=ts, frame_id=SENSOR, id=name, frame_locked=True,
                                       arrows=[prim] if prim is not None else []))
    return fm.SceneUpdate(entities=entities)


def log(ns: int, level: int, message: str, name: str = "supervisor", file: str = "", line: int = 0) -> fm.Log:
    """foxglove.Log; level as Foxglove's LogLevel (2 info, 4 error, 5 fatal)."""
    return fm.Log(timestamp=timestamp(ns), level=_LEVELS[level], message=message, name=name, file=file,
                  line=line)


_LEVELS = (fm.LogLevel.Unknown, fm.LogLevel.Debug, fm.LogLevel.Info, fm.LogLevel.Warning, fm.LogLevel.Error,
           fm.LogLevel.Fatal)

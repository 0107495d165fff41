"""The whole rig config, and everything that spans sections: the checks and the lookups that read more than
one section (a drive's torque limit beside the safety limit, a fault's node among the joints).

The section modules are leaves: they import rig.config.base and the sections they are made of, never this
module (tests/config/test_imports.py). What needs two sections lives here, called from RigConfig's
validator once the per-joint lengths agree; each message names the key path and the key it was compared
with.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from rig.sensor.equations import WRENCH_AXES, axis_ranges

from .arm import COUNT_HALF_RANGE, ArmConfig, JointConfig
from .base import Section
from .bus import BusConfig, TimingConfig
from .control import ControlConfig
from .estimation import EstimationConfig
from .faults import FaultConfig, NodeRef
from .homing import ApproachConfig, HomingConfig
from .plant import PlantConfig
from .run import RunConfig
from .safety import HEARTBEAT_COUNTER_WRAP, SafetyConfig
from .sensor import SensorConfig
from .task import TaskConfig


class RigConfig(Section):
    name: str = Field("UARM", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="names files (calibrations/<name>-ft<id>): letters, digits, _ . -")
    seed: int = Field(0, ge=0, lt=1 << 64, description="numpy's SeedSequence takes a non-negative int")
    timing: TimingConfig = TimingConfig()
    bus: BusConfig = BusConfig()
    arm: ArmConfig
    joints: tuple[JointConfig, ...] = Field(min_length=1)
    sensor: SensorConfig
    task: TaskConfig = TaskConfig()
    control: ControlConfig = ControlConfig()
    estimation: EstimationConfig = EstimationConfig()
    plant: PlantConfig = PlantConfig()
    safety: SafetyConfig
    run: RunConfig = RunConfig()  # which files a run writes beside its record
    homing: HomingConfig = HomingConfig()
    approach: ApproachConfig = ApproachConfig()
    faults: tuple[FaultConfig, ...] = ()  # injected into the simulated rig only (sim_backend.faults)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @model_validator(mode="after")
    def _consistent(self) -> RigConfig:
        n = len(self.arm.links)
        if len(self.joints) != n:
            raise ValueError(f"joints has {len(self.joints)} entries but arm.links has {n}")
        per_joint = {
            "task.disturbance.amplitudes": self.task.disturbance.amplitudes,
            "task.disturbance.frequencies_hz": self.task.disturbance.frequencies_hz,
            "control.rho": self.control.rho,
            "plant.mass_factors": self.plant.mass_factors,
            "plant.inertia_factors": self.plant.inertia_factors,
            "plant.viscous_friction": self.plant.viscous_friction,
            "plant.coulomb_friction": self.plant.coulomb_friction,
            "plant.torque_constant_error": self.plant.torque_constant_error,
        }
        for key, values in per_joint.items():
            if len(values) != n:
                raise ValueError(f"{key} has {len(values)} entries, expected one per joint ({n})")
        ids = [j.node_id for j in self.joints] + [self.sensor.node_id]
        if len(set(ids)) != len(ids):
            raise ValueError(f"node ids must be distinct, got joints {ids[:-1]} and sensor {ids[-1]}")
        check_ranges(self)
        check_estimation(self)
        check_safety(self)
        check_faults(self)
        return self


def check_ranges(cfg: RigConfig) -> None:
    """Values typed and finite that are still out of physical reach of another section's."""
    rate = cfg.timing.rate_hz
    nyquist = rate / 2.0
    dist = cfg.task.disturbance
    for i, joint in enumerate(cfg.joints):
        drive = joint.motor.torque_limit
        # One period's motion at the velocity limit must stay well inside the wire count's half range, or
        # the host could not unwrap the count (and the velocity check would read a wrapped, slower joint).
        counts = joint.velocity_limit / rate * joint.encoder.counts_per_joint_rev / (2 * math.pi)
        if counts >= COUNT_HALF_RANGE / 4:
            raise ValueError(
                f"joints.{i}.velocity_limit: {joint.velocity_limit} rad/s moves {counts:.4g} counts a period,"
                f" beyond what ENC_STATE's {COUNT_HALF_RANGE * 2}-count wire can follow at timing.rate_hz"
            )
        if abs(dist.amplitudes[i]) > drive:
            raise ValueError(
                f"task.disturbance.amplitudes.{i}: {dist.amplitudes[i]} N·m is beyond joints.{i}.motor."
                f"torque_limit = {drive} N·m (a disturbance no drive of this arm could meet)"
            )
        if dist.frequencies_hz[i] >= nyquist:
            raise ValueError(
                f"task.disturbance.frequencies_hz.{i}: {dist.frequencies_hz[i]} Hz is not below the control "
                f"rate's Nyquist frequency {nyquist:g} Hz (timing.rate_hz / 2)"
            )
        if cfg.plant.coulomb_friction[i] > drive:
            raise ValueError(
                f"plant.coulomb_friction.{i}: {cfg.plant.coulomb_friction[i]} N·m is beyond joints.{i}.motor."
                f"torque_limit = {drive} N·m: the joint could never move"
            )
    preload = cfg.plant.sensor.preload
    if preload > cfg.sensor.cell_range:
        raise ValueError(
            f"plant.sensor.preload: {preload} N is beyond sensor.cell_range = {cfg.sensor.cell_range} N"
        )


def check_estimation(cfg: RigConfig) -> None:
    """One rule for every estimator: each frequency of the chosen method (its *_hz keys: a cut-off, a
    bandwidth) lies below the control rate's Nyquist frequency. Only the chosen method's: a config switching
    methods by `method` alone keeps the others' settings, which need not suit this rate."""
    method = cfg.estimation.method
    section = getattr(cfg.estimation, method, None)
    nyquist = cfg.timing.rate_hz / 2.0
    for key in type(section).model_fields if section is not None else ():
        value = getattr(section, key)
        if key.endswith("_hz") and value >= nyquist:
            raise ValueError(
                f"estimation.{method}.{key}: {value:g} Hz is not below the control rate's Nyquist "
                f"frequency {nyquist:g} Hz (timing.rate_hz / 2)"
            )


def check_safety(cfg: RigConfig) -> None:
    """Cross-section consistency of the safety limits; raises ValueError naming the key path."""
    s = cfg.safety
    n = len(cfg.joints)
    if len(s.torque_limits) != n:
        raise ValueError(
            f"safety.torque_limits has {len(s.torque_limits)} entries, expected one per joint ({n})"
        )
    for i, (limit, joint) in enumerate(zip(s.torque_limits, cfg.joints, strict=True)):
        drive = joint.motor.torque_limit
        if limit > drive:
            raise ValueError(
                f"safety.torque_limits.{i}: {limit} N·m is above {joint.name}'s drive limit "
                f"joints.{i}.motor.torque_limit = {drive} N·m"
            )
    ranges = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)
    if s.force_limits is not None:
        for i, (limit, top) in enumerate(zip(s.force_limits, ranges, strict=True)):
            if limit > top:
                raise ValueError(
                    f"safety.force_limits.{i} ({WRENCH_AXES[i]}): {limit} is above the sensor's range "
                    f"{top:.4g} (sensor.cell_range, d1, d2)"
                )
    forces = force_limits(cfg)
    for i, axis in enumerate((0, 5)):
        limit = s.constraint_force_limits[i]
        if limit >= forces[axis]:  # force_limit is checked first: at or above it this never trips
            raise ValueError(
                f"safety.constraint_force_limits.{i} ({WRENCH_AXES[axis]}): {limit} is not below the "
                f"{WRENCH_AXES[axis]} force limit {forces[axis]:.4g}, so it could never trip"
            )
    # A run of cycles the host may stay blind (no frame, a non-finite state, late cycles) must end before
    # a drive's watchdog would act on its own: the host trips first and says why.
    for key, cycles in (("missing_cycles", s.missing_cycles),
                        ("state_not_finite_cycles", s.state_not_finite_cycles),
                        ("overrun_cycles", s.overrun_cycles)):
        blind = cycles / cfg.timing.rate_hz
        for i, joint in enumerate(cfg.joints):
            if blind >= joint.motor.watchdog_s:
                raise ValueError(
                    f"safety.{key}: {cycles} cycles ({blind * 1e3:.4g} ms) is not shorter "
                    f"than joints.{i}.motor.watchdog_s ({joint.motor.watchdog_s * 1e3:.4g} ms): the drive "
                    "would brake on its own before the host noticed and said why"
                )
    if s.state_not_finite_cycles < s.missing_cycles:
        raise ValueError(
            f"safety.state_not_finite_cycles: {s.state_not_finite_cycles} is below safety.missing_cycles = "
            f"{s.missing_cycles}: a frame that has not come yet would be reported as a non-finite state"
        )
    rate = cfg.timing.rate_hz
    if s.overrun_window[1] > rate:
        raise ValueError(f"safety.overrun_window.1: {s.overrun_window[1]} cycles is longer than one second "
                         f"at timing.rate_hz = {rate:g}")
    if s.frozen_cycles is not None and s.frozen_cycles > rate:
        raise ValueError(f"safety.frozen_cycles: {s.frozen_cycles} cycles is longer than one second at "
                         f"timing.rate_hz = {rate:g}: a stuck channel would go unnoticed that long")
    m, n_window = s.overrun_window
    for i, v in enumerate(s.overrun_window):
        if v < 1:
            raise ValueError(f"safety.overrun_window.{i}: must be >= 1, got {v}")
    if m > n_window:
        raise ValueError(
            f"safety.overrun_window: M = {m} late cycles cannot fit in the last N = {n_window} cycles, so it "
            "could never trip; expected [M, N] with M <= N"
        )
    if s.heartbeat_timeout_s <= cfg.timing.heartbeat_period_s:
        raise ValueError(
            f"safety.heartbeat_timeout_s: {s.heartbeat_timeout_s} s must exceed "
            f"timing.heartbeat_period_s = {cfg.timing.heartbeat_period_s} s, or every healthy node trips"
        )
    longest = HEARTBEAT_COUNTER_WRAP * cfg.timing.heartbeat_period_s
    if s.heartbeat_timeout_s >= longest:
        raise ValueError(
            f"safety.heartbeat_timeout_s: {s.heartbeat_timeout_s} s is not shorter than "
            f"{HEARTBEAT_COUNTER_WRAP} heartbeat periods ({longest:g} s), the heartbeat counter's wrap"
        )
    for i, (ref, limit) in enumerate(zip(cfg.task.force_reference, s.constraint_force_limits, strict=True)):
        if abs(ref) >= limit:
            raise ValueError(
                f"task.force_reference.{i}: {ref} is not inside safety.constraint_force_limits.{i} = "
                f"{limit}: the run would trip by design"
            )


def force_limits(cfg: RigConfig) -> tuple[float, ...]:
    """The per-axis wrench limits in force: explicit force_limits, else force_fraction of the ranges."""
    s = cfg.safety
    if s.force_limits is not None:
        return tuple(float(v) for v in s.force_limits)
    ranges = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)
    return tuple(float(s.force_fraction * r) for r in ranges)


def node_ids(cfg: RigConfig) -> dict[str, int]:
    """The names a fault may use for a node: each joint's name and "daq"."""
    return {**{j.name: j.node_id for j in cfg.joints}, "daq": cfg.sensor.node_id}


def resolve_node(cfg: RigConfig, ref: NodeRef) -> int:
    """A node reference -> its node id; ValueError naming what is configured."""
    names = node_ids(cfg)
    if isinstance(ref, int) and not isinstance(ref, bool):
        if ref in names.values():
            return ref
    elif ref in names:
        return names[ref]
    raise ValueError(f"node {ref!r} is not configured; expected one of {', '.join(names)} or its node id")


def check_faults(cfg: RigConfig) -> None:
    """Every fault names a configured node (a joint where only a drive makes sense) and a known message."""
    from firmware_protocol.catalogue import CATALOGUE

    joints = {j.node_id for j in cfg.joints}
    messages = [spec.name for spec in CATALOGUE]
    top = 1 << (cfg.sensor.adc_bits - 1)
    for i, fault in enumerate(cfg.faults):
        where = f"faults.{i} ({fault.kind})"
        value = getattr(fault, "value", None)
        if fault.kind == "sensor_stuck" and value is not None and not -top <= value < top:
            raise ValueError(f"{where}.value: ADC code {value} is outside [{-top}, {top - 1}] "
                             f"(sensor.adc_bits = {cfg.sensor.adc_bits})")
        ref = getattr(fault, "node", None)
        if ref is not None:
            try:
                node = resolve_node(cfg, ref)
            except ValueError as exc:
                raise ValueError(f"{where}.node: {exc}") from None
            if fault.kind in ("encoder_jump", "drive_fault") and node not in joints:
                raise ValueError(f"{where}.node: {ref!r} is not a joint; {fault.kind} needs a joint's drive")
        if ref is not None and getattr(fault, "direction", "to_host") == "to_nodes":
            raise ValueError(f"{where}.node: the host's frames go to every node; drop node with to_nodes")
        frame = getattr(fault, "frame", None)
        if frame is not None and frame not in messages:
            raise ValueError(
                f"{where}.frame: {frame!r} is not a message; expected one of {', '.join(messages)}"
            )

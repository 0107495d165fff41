"""The simulated hardware in C (sim_backend/csrc): the plant, the nodes and the SYNC cycle of
sim_backend.cycle, frame for frame the same, built from the same parameters.

The C is the nodes' reference firmware (csrc/joint_node.c, csrc/daq_node.c, packing with the generated
codec csrc/uarm.c), the plant on the rule (csrc/rule_plant.c) and the SYNC cycle (csrc/sim_cycle.c). It is
built from the public parameters of the Python objects (`hardware_params`: each one's `c_params()`); its
state lives in C only, and the plant and nodes here read it from there, with the Python's attributes and
methods. sim_backend.hardware picks which implementation runs a SimRig, and says why the Python one when
it is the Python one.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from types import ModuleType
from typing import Any

import numpy as np

from firmware_protocol.catalogue import CATALOGUE
from rig.config import RigConfig
from rig.model.constraint import ConstraintError

from .faults import Frame
from .frames import DETAIL_MAX
from .nodes.daq import LoadCellChain
from .nodes.joint import DriveParameters, FaultCode, JointCounters, NodeState
from .plant import TWO_PI, PlantError, PlantModel, PlantState, RulePlant, state_layout, state_of
from .power import first_boot

_COUNT_BITS = CATALOGUE.spec("ENC_STATE").signal("count").length
_OPERATIONAL = NodeState.OPERATIONAL


def hardware_params(model: PlantModel, drives: list[DriveParameters], daq_node_id: int, chain: LoadCellChain,
                    period: float, heartbeat_every: int, boot: int = 1) -> dict[str, Any]:
    """The C's struct of constants (csrc/csim_module.c reads it by these names), from public parameters."""
    rule = model.dynamics.c_params()
    dist = model.disturbance.c_params()
    m0, m1, _ = rule["masses_moments"]
    names = ("h11", "h22", "w12", "w13", "w23", "cc", "sc", "cpsi", "spsi", "gx", "gy", "g3", "jc3",
             "l1", "l2", "beta", "b_wrist", "k", "branch", "c")
    q1 = model.start(None)  # where the Python plant starts: the trajectory's start, at rest
    return {
        **{k: rule[k] for k in names}, "gravity": int(rule["gravity"]), "m0": m0, "m1": m1,
        "max_s2": 1.0 - rule["min_cos_u"] * rule["min_cos_u"], "two_pi": TWO_PI,
        **model.c_params(),
        "disturbance": int(dist["enabled"]), "amplitudes": dist["amplitudes"], "omegas": dist["omegas"],
        "centre": dist["centre"], "inv_2mu2": dist["inv_2mu2"], "onset": dist["onset"],
        "period": period, "heartbeat_every": heartbeat_every, "count_bits": _COUNT_BITS,
        "detail_max": DETAIL_MAX, "boot": boot,
        "joints": [d.c_params() for d in drives],
        "daq_node_id": daq_node_id, **chain.c_params(),
        "q1": q1, "dq1": 0.0,
    }


class CompiledHardware:
    """The C plant, nodes and SYNC cycle of one rig, with the same surface as cycle.PythonHardware."""

    core = "compiled"

    def __init__(self, csim: ModuleType, cfg: RigConfig, drives: list[DriveParameters], daq_node_id: int,
                 chain: LoadCellChain, heartbeat_every: int) -> None:
        model = PlantModel(cfg)
        period = cfg.timing.period
        params = hardware_params(model, drives, daq_node_id, chain, period, heartbeat_every, first_boot(cfg))
        self._c = c = csim.Hardware(params, chain.draw_block)  # the DAQ's noise: the chain's own stream
        self._reach_error = csim.ReachError
        self.plant = CompiledPlant(model, c, csim.ReachError)
        self.joints = [CompiledJoint(c, i, d) for i, d in enumerate(drives)]
        self.daq = CompiledDAQ(c, daq_node_id, chain)
        self.nodes: dict[int, CompiledJoint | CompiledDAQ] = {j.node_id: j for j in self.joints}
        self.nodes[daq_node_id] = self.daq
        self._handle = c.handle

    @property
    def syncs(self) -> int:
        return self._c.syncs

    def place(self, q1: float) -> None:
        """The arm moved to q1 at rest by a hand, not by the drives (a brake on holds it there)."""
        self.plant.reset(q1, 0.0, t=self.plant.t)

    def time_disturbance_from(self, t: float) -> None:
        """τd timed from t (s) on: the drives were enabled then (Disturbance.origin)."""
        self._c.set_disturbance_origin(float(t))
        self.plant.disturbance.origin = float(t)

    def power_up(self, boot: int, zeros: tuple[float, ...]) -> None:
        """The drives powered up again: their boot count, and each one's count 0 at zeros[i] (rad)."""
        self._c.power_up(int(boot), tuple(float(z) for z in zeros))
        for joint, z in zip(self.joints, zeros, strict=True):
            joint.encoder = dataclasses.replace(joint.encoder, zero_offset=float(z))

    @property
    def last_counter(self) -> int | None:
        return self._c.last_counter

    def take(self, frame_id: int, data: bytes) -> list[Frame] | bool | None:
        """SYNC -> its answers; TORQUE_CMD -> whether it was fresh; None: not one of these (or not a valid
        one: SimRig decodes it, and counts what is wrong)."""
        try:
            return self._handle(frame_id, data)
        except self._reach_error as exc:
            t, steps, _, _ = self._c.plant_info()
            error = _reach_error(self.plant, exc.args[0])
            raise PlantError(f"plant step {steps + 1} (t = {t:.4f} s): {error}") from None


def _reach_error(plant: RulePlant, q1: float) -> ConstraintError:
    """The constraint's own error at q1, where the compiled σ failed (the same message as the Python's)."""
    try:
        plant.constraint.sigma_terms(q1)
    except ConstraintError as exc:
        return exc
    return ConstraintError(f"q1 = {q1:.6f} rad is outside the rule's reach")


class CompiledPlant(RulePlant):
    """The plant on the rule whose state and integrator live in C (csrc/rule_plant.c): the methods and
    readings of sim_backend.plant.ConstrainedPlant, its checks and error messages."""

    def __init__(self, model: PlantModel, c: Any, reach_error: type[Exception]) -> None:
        super().__init__(model)
        self._c = c
        self._reach = reach_error
        self._seen: int | None = None  # the C plant's version of what is read below
        self._raw: tuple[float, bytes] = (0.0, b"")  # (t, the state's doubles) of that version
        self._cached: PlantState | None = None  # ... as the PlantState, made when asked for
        self._floats: tuple[float, ...] | None = None  # ... as floats, unpacked when asked for
        self._unpack = struct.Struct(f"{sum(w for _, w in state_layout(self.n))}d").unpack

    @property
    def steps(self) -> int:
        return self._c.plant_info()[1]

    @property
    def t(self) -> float:
        return self._c.plant_info()[0]

    @t.setter
    def t(self, value: float) -> None:
        if not math.isfinite(value):
            raise PlantError(f"plant clock must be a finite time in s, got {value!r}")
        self._c.plant_set_time(float(value))

    def reset(self, q1: float | None = None, dq1: float = 0.0, *, t: float = 0.0) -> None:
        q1 = self.model.start(q1)
        try:
            self._c.plant_reset(q1, float(dq1), float(t))
        except self._reach:
            raise PlantError(f"plant reset: {_reach_error(self, q1)}") from None

    def step(self, tau: np.ndarray, dt: float) -> None:
        self.model.check(tau, dt, self.steps + 1)  # the Python's checks and messages; the C applies the gain
        t0, t1, t2 = (float(v) for v in (tau.tolist() if isinstance(tau, np.ndarray) else tau))
        try:
            self._c.plant_step(t0, t1, t2, float(dt))
        except self._reach as exc:
            t, steps, _, _ = self._c.plant_info()
            error = _reach_error(self, exc.args[0])
            raise PlantError(f"plant step {steps + 1} (t = {t:.4f} s): {error}") from None

    def _read(self) -> None:
        """The C state of its present version, once a version (the runner reads it every cycle)."""
        version = self._c.version
        if self._seen != version:
            try:
                self._raw = self._c.state()
            except self._reach as exc:
                raise _reach_error(self, exc.args[0]) from None  # as the Python's terms() raises it
            self._cached = self._floats = None
            self._seen = version

    @property
    def state(self) -> PlantState:
        self._read()
        if self._cached is None:
            t, raw = self._raw
            # read-only, one buffer, as the Python's
            self._cached = state_of(t, np.frombuffer(raw, dtype=np.float64), self.n)
        return self._cached

    @property
    def state_values(self) -> tuple[float, ...]:
        self._read()
        if self._floats is None:
            self._floats = self._unpack(self._raw[1])
        return self._floats


class CompiledJoint:
    """A joint node whose state machine runs in C (csrc/joint_node.c): JointNode's attributes and inputs."""

    def __init__(self, c: Any, index: int, parameters: DriveParameters) -> None:
        self._c, self._i = c, index
        self.parameters = p = parameters
        self.name, self.node_id, self.encoder = p.name, p.node_id, p.encoder
        self.torque_limit, self.watchdog_periods = p.torque_limit, p.watchdog_periods

    def _get(self, k: int) -> Any:
        return self._c.joint(self._i)[k]

    state = property(lambda self: NodeState(self._get(0)))
    enabled = property(lambda self: bool(self._get(1)))
    brake = property(lambda self: bool(self._get(2)))
    torque = property(lambda self: self._get(3))
    watchdog_tripped = property(lambda self: bool(self._get(4)))
    fault_code = property(lambda self: FaultCode(self._get(5)))
    periods_without_command = property(lambda self: self._get(6))
    heartbeat_counter = property(lambda self: self._get(7))
    counters = property(lambda self: JointCounters(*self._c.joint(self._i)[8:]))

    @property
    def drives(self) -> bool:
        """True while the drive applies torque: operational with the brake released (JointNode.drives)."""
        state, _, brake = self._c.joint(self._i)[:3]
        return state == _OPERATIONAL and not brake

    def boot(self) -> list[int]:
        return [NodeState(s) for s in self._c.joint_boot(self._i)]

    def nmt(self, command: int) -> list[int]:
        return [NodeState(s) for s in self._c.joint_nmt(self._i, int(command))]

    def command(self, torque: float, fresh: bool) -> None:
        self._c.joint_command(self._i, float(torque), bool(fresh))

    def trip(self, code: int) -> None:
        self._c.joint_trip(self._i, int(code))

    def tick(self) -> bool:
        return self._c.joint_tick(self._i)

    def counts(self, q: float) -> int:
        return self._c.joint_counts(self._i, float(q))

    def next_heartbeat_counter(self) -> int:
        return self._c.joint_next_heartbeat(self._i)


class CompiledDAQ:
    """The DAQ node whose state and sampling run in C (csrc/daq_node.c): DAQNode's attributes and inputs.

    Setting `chain` to another sampler (sim_backend.fixture) makes the C call it instead of sampling
    itself; the node's own chain then continues the noise stream where the C left it, and hands the rest
    back when it is set again.
    """

    def __init__(self, c: Any, node_id: int, chain: LoadCellChain) -> None:
        self._c = c
        self.name, self.node_id = "daq", node_id
        self._own = chain
        self._chain: Any = chain

    state = property(lambda self: NodeState(self._c.daq()[0]))
    heartbeat_counter = property(lambda self: self._c.daq()[1])
    nmt_refused = property(lambda self: self._c.daq()[2])

    @property
    def chain(self) -> Any:
        return self._chain

    @chain.setter
    def chain(self, value: Any) -> None:
        own = self._own
        if value is own:
            rows = own.unused_noise()
            if rows:  # the rows the chain did not use go back to the C, in stream order
                self._c.give_noise(np.array(rows, dtype=np.float64))
            self._c.set_external(None)
        else:
            if self._chain is own:
                rows = np.frombuffer(self._c.take_noise(), dtype=np.float64).reshape(-1, 2, 6).tolist()
                own.keep_noise(rows)
            self._c.set_external(lambda wrench: value.sample(np.array(wrench)))
        self._chain = value

    def boot(self) -> list[int]:
        return [NodeState(s) for s in self._c.daq_boot()]

    def nmt(self, command: int) -> list[int]:
        return [NodeState(s) for s in self._c.daq_nmt(int(command))]

    def next_heartbeat_counter(self) -> int:
        return self._c.daq_next_heartbeat()


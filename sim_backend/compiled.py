"""Which simulator core runs a SimRig: the compiled one (sim_backend/csrc) or the Python reference.

The compiled core is the nodes' reference firmware in C (csrc/joint_node.c, csrc/daq_node.c, packing
with the generated codec csrc/uarm.c), the plant on the rule (csrc/rule_plant.c) and the SYNC cycle
(csrc/sim_cycle.c). A SimRig hands it its nodes, plant and SYNC cycle at construction when it can run
the configuration; from then on the node and plant state lives in the compiled core only, and the
views here (`rig.joints`, `rig.daq`, `rig.plant`) read it from there. SimRig's own Python code still
decodes NMT and bad frames, applies the frame filters and sorts each batch; the state machine it drives
is the C one. The Python nodes and plant stay the readable reference and the fallback, whole, when:
- the extension is not built (no C compiler at install), or UARM_PURE_PYTHON=1 is set;
- a node hook injects faults (cfg.faults of a node kind: silent, encoder_jump, sensor_stuck,
  sensor_saturated, drive_fault; or hooks given to SimRig): those act per node inside the cycle, which
  only the Python SimRig exposes. Frame faults (drop, delay, duplicate, reorder, bus_off, estop) act on
  the frames around the cycle, in SimRig's Python, and run with either core;
- inside `with pure_python():` (tests and benches comparing the two in one process);
- the rig is not the one the C models: not 3 joints, a plant other than ConstrainedPlant (a contact
  model of its own), a DAQ chain other than LoadCellChain at construction, an ADC wider than DAQ_A's
  channel fields.
`CORE` says whether the extension can run at all, `describe()` in a line; `SimRig.core` which one runs.
"""

from __future__ import annotations

import contextlib
import math
import struct
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.cores import ENV, forced_python
from rig.model.constraint import MIN_COS_U, ConstraintError
from rig.model.contact import wrench_components

from .faults import NodeHooks
from .nodes.daq import DAQNode, LoadCellChain
from .nodes.joint import _COUNT, FaultCode, JointCounters, JointNode, NodeState
from .plant import TWO_PI, ConstrainedPlant, PlantError, PlantState, state_layout, state_of

if TYPE_CHECKING:
    from .simrig import SimRig

try:
    from . import _csim
except ImportError as exc:  # not built: the Python SimRig runs
    _csim = None
    _MISSING = str(exc)
else:
    _MISSING = ""

FORCE_PYTHON_ENV = ENV  # the one rule of every core (firmware_protocol.cores), read here at import
_FORCED = forced_python()
CORE = "compiled" if _csim is not None and not _FORCED else "python"
# cfg.faults kinds that act through NodeHooks, inside the cycle
NODE_FAULT_KINDS = frozenset({"silent", "encoder_jump", "sensor_stuck", "sensor_saturated", "drive_fault"})
_python_here = 0  # > 0 inside pure_python()


@contextlib.contextmanager
def pure_python() -> Iterator[None]:
    """SimRigs constructed inside run the Python core, whatever CORE says."""
    global _python_here
    _python_here += 1
    try:
        yield
    finally:
        _python_here -= 1


def describe(rig: SimRig | None = None) -> str:
    """One line for `rig --version` and meta.yaml: which simulator core runs, and why not the other.

    With `rig`: the core that runs that SimRig (a configuration may need the Python one, say why).
    """
    if rig is not None and rig.core != "compiled":
        return rig.core
    if CORE == "compiled":
        return "compiled (sim_backend._csim: C nodes, plant and SYNC cycle)"
    if _csim is not None:
        return f"python ({FORCE_PYTHON_ENV} is set)"
    return f"python (sim_backend._csim not built: {_MISSING})"


def unsupported(rig: SimRig) -> str | None:
    """Why the compiled core cannot run this SimRig (a short phrase), or None if it can."""
    if CORE != "compiled":
        return describe().removeprefix("python (").removesuffix(")")
    if _python_here:
        return "pure_python() requested"
    hooks = rig.hooks
    if hooks is rig.faults and rig.faults is not None:
        kinds = sorted({r.fault.kind for r in rig.faults.rules} & NODE_FAULT_KINDS)
        if kinds:
            return f"fault injection inside the cycle: {', '.join(kinds)}"
    elif type(hooks) is not NodeHooks:
        return f"node hooks {type(hooks).__name__} act inside the cycle"
    if rig.cfg.n_joints != 3 or len(rig.joints) != 3:
        return f"{rig.cfg.n_joints} joints (the compiled core models 3)"
    if rig.cfg.task.constraint is None:
        return "free space (task.constraint null: the compiled core models the arm on the rule only)"
    if type(rig.plant) is not ConstrainedPlant:
        return f"plant {type(rig.plant).__name__} (the compiled core models ConstrainedPlant)"
    if rig.plant.disturbance.n != 3:
        return f"a disturbance on {rig.plant.disturbance.n} joints"
    if type(rig.daq.chain) is not LoadCellChain:
        return f"DAQ chain {type(rig.daq.chain).__name__}"
    scale = rig.daq.chain._scale
    field = CATALOGUE.spec("DAQ_A").signal("ch_1")
    if scale.min_count < field.raw_min or scale.max_count > field.raw_max:
        return f"ADC codes {scale.min_count}..{scale.max_count} wider than DAQ_A.ch_1"
    return None


def compiled_core(rig: SimRig) -> str:
    """Hand `rig`'s nodes, plant and SYNC cycle to the compiled core if it can run them.

    Returns what SimRig.core says: "compiled", or "python (<why>)".
    """
    why = unsupported(rig)
    if why is not None:
        return f"python ({why})"
    core = _csim.Core(_spec(rig), rig.daq.chain.draw_block)
    rig._core = _Cycle(core, rig)
    rig.joints = [_JointView(core, i, j) for i, j in enumerate(rig.joints)]
    rig.daq = _DAQView(core, rig.daq)
    rig.nodes = {j.node_id: j for j in rig.joints}
    rig.nodes[rig.daq.node_id] = rig.daq
    rig.plant = _PlantView(core, rig.plant)
    return "compiled"


def _spec(rig: SimRig) -> dict[str, Any]:
    """The floats the C core runs on, taken from the Python objects that derive them from the config."""
    from .simrig import _DETAIL_MAX

    plant = rig.plant
    rule, con, dist = plant._reduced, plant.constraint, plant.disturbance
    k = math.sqrt(1.0 + con.beta * con.beta)  # as RuleDynamics._make_terms: θ = ψ + u by rotation
    ex, ey = wrench_components(1.0, 0.0, con)[:2]  # (Fx, Fy) per unit λ1
    p = rig.cfg.plant
    chain = rig.daq.chain
    return {
        "h11": rule._h11, "h22": rule._h22, "w12": rule._w12, "w13": rule._w13, "w23": rule._w23,
        "cc": rule._cc, "sc": rule._sc, "cpsi": 1.0 / k, "spsi": con.beta / k,
        "gravity": int(rule._gravity), "gx": rule._gx, "gy": rule._gy, "m0": rule._m[0], "m1": rule._m[1],
        "g3": rule._g3, "jc3": rule._jc3,
        "l1": con.l1, "l2": con.l2, "beta": con.beta, "b_wrist": con._b_wrist, "k": con._k,
        "branch": float(con.branch), "max_s2": 1.0 - MIN_COS_U * MIN_COS_U, "c": con.c, "two_pi": TWO_PI,
        "ex": ex, "ey": ey,
        "viscous": list(p.viscous_friction), "coulomb": list(p.coulomb_friction),
        "inverse_velocity": plant._inverse_velocity, "gain": list(plant._gain), "substeps": plant.substeps,
        "disturbance": int(dist.enabled), "amplitudes": [a for a, _ in dist._terms],
        "omegas": [w for _, w in dist._terms], "centre": dist.centre, "inv_2mu2": dist._inv_2mu2,
        "onset": dist.onset,
        "period": rig.period, "heartbeat_every": rig.heartbeat_every, "count_bits": _COUNT.length,
        "detail_max": _DETAIL_MAX,
        "joints": [
            {"node_id": j.node_id, "rad_per_count": j.encoder.rad_per_count, "sign": j.encoder.sign,
             "zero_offset": j.encoder.zero_offset, "torque_limit": j.torque_limit,
             "watchdog_periods": j.watchdog_periods}
            for j in rig.joints
        ],
        "daq_node_id": rig.daq.node_id, "forward": chain._inverse.ravel().tolist(),
        "offset_a": chain.offsets[0].tolist(), "offset_b": chain.offsets[1].tolist(),
        "preload": chain._preload, "cell_range": chain._range,
        "newton_per_count": chain._scale.newton_per_count,
        "min_code": chain._scale.min_count, "max_code": chain._scale.max_count,
        "q1": plant._q1, "dq1": plant._dq1,
    }


def _reach_error(plant: ConstrainedPlant, q1: float) -> ConstraintError:
    """The constraint's own error at q1, where the compiled σ failed (the same message as the Python's)."""
    try:
        plant.constraint.sigma_terms(q1)
    except ConstraintError as exc:
        return exc
    return ConstraintError(f"q1 = {q1:.6f} rad is outside the rule's reach")


class _Cycle:
    """SimRig's seam to the compiled SYNC cycle: the frames it takes, and the clock it keeps."""

    def __init__(self, core: Any, rig: SimRig) -> None:
        self._core = core
        self._handle = core.handle
        self._counters = rig.counters
        self._plant: ConstrainedPlant = rig.plant

    @property
    def syncs(self) -> int:
        return self._core.syncs

    @property
    def last_counter(self) -> int | None:
        return self._core.last_counter

    def handle(self, frame_id: int, data: bytes) -> list | tuple | None:
        """SYNC -> its answers (a list); TORQUE_CMD -> () once applied; None: a frame for the Python."""
        try:
            out = self._handle(frame_id, data)
        except _csim.ReachError as exc:
            t, steps, _, _ = self._core.plant_info()
            error = _reach_error(self._plant, exc.args[0])
            raise PlantError(f"plant step {steps + 1} (t = {t:.4f} s): {error}") from None
        if out is False:
            self._counters["stale_torque"] += 1
            return ()
        return () if out is True else out


class _PlantView(ConstrainedPlant):
    """The ConstrainedPlant whose state lives in the compiled core: same constants, same methods."""

    _STATE = ("_q1", "_dq1", "_tau_a", "_terms_now", "_t", "_t_carry", "_td_now", "_state", "_values",
              "steps")

    def __init__(self, core: Any, plant: ConstrainedPlant) -> None:  # not super().__init__: it would reset
        self.__dict__.update({k: v for k, v in vars(plant).items() if k not in self._STATE})
        self._core = core
        self._seen: int | None = None  # the core's plant version of what is read below
        self._raw: tuple[float, bytes] = (0.0, b"")  # (t, the state's doubles) of that version
        self._cached: PlantState | None = None  # ... as the PlantState, made when asked for
        self._floats: tuple[float, ...] | None = None  # ... as floats, unpacked when asked for
        self._unpack = struct.Struct(f"{sum(w for _, w in state_layout(self.n))}d").unpack

    @property
    def steps(self) -> int:
        return self._core.plant_info()[1]

    @property
    def t(self) -> float:
        return self._core.plant_info()[0]

    @t.setter
    def t(self, value: float) -> None:
        if not math.isfinite(value):
            raise PlantError(f"plant clock must be a finite time in s, got {value!r}")
        self._core.plant_set_time(float(value))

    def reset(self, q1: float | None = None, dq1: float = 0.0, *, t: float = 0.0) -> None:
        q1 = self.reference.q1_start if q1 is None else float(q1)
        try:
            self._core.plant_reset(q1, float(dq1), float(t))
        except _csim.ReachError:
            raise PlantError(f"plant reset: {_reach_error(self, q1)}") from None

    def step(self, tau: np.ndarray, dt: float) -> None:
        self._check(tau, dt)  # the Python's checks and messages (they name self.steps + 1)
        t0, t1, t2 = (float(v) for v in (tau.tolist() if isinstance(tau, np.ndarray) else tau))
        try:
            self._core.plant_step(t0, t1, t2, float(dt))
        except _csim.ReachError as exc:
            t, steps, _, _ = self._core.plant_info()
            error = _reach_error(self, exc.args[0])
            raise PlantError(f"plant step {steps + 1} (t = {t:.4f} s): {error}") from None

    def _read(self) -> None:
        """The core's state of its present version, once a version (the runner reads it every cycle)."""
        version = self._core.version
        if self._seen != version:
            try:
                self._raw = self._core.state()
            except _csim.ReachError as exc:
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


class _JointView(JointNode):
    """A joint node whose state machine runs in the compiled core (csrc/joint_node.c)."""

    def __init__(self, core: Any, index: int, joint: JointNode) -> None:  # no super().__init__: no state here
        self._core, self._i = core, index
        self.name, self.node_id, self.encoder = joint.name, joint.node_id, joint.encoder
        self.torque_limit, self.watchdog_periods = joint.torque_limit, joint.watchdog_periods

    def _get(self, k: int) -> Any:
        return self._core.joint(self._i)[k]

    state = property(lambda self: NodeState(self._get(0)))
    enabled = property(lambda self: bool(self._get(1)))
    brake = property(lambda self: bool(self._get(2)))
    torque = property(lambda self: self._get(3))
    watchdog_tripped = property(lambda self: bool(self._get(4)))
    fault_code = property(lambda self: FaultCode(self._get(5)))
    periods_without_command = property(lambda self: self._get(6))
    heartbeat_counter = property(lambda self: self._get(7))
    counters = property(lambda self: JointCounters(*self._core.joint(self._i)[8:]))

    def boot(self) -> list[int]:
        return [NodeState(s) for s in self._core.joint_boot(self._i)]

    def nmt(self, command: int) -> list[int]:
        return [NodeState(s) for s in self._core.joint_nmt(self._i, int(command))]

    def command(self, torque: float, fresh: bool) -> None:
        self._core.joint_command(self._i, float(torque), bool(fresh))

    def trip(self, code: int) -> None:
        self._core.joint_trip(self._i, int(code))

    def tick(self) -> bool:
        return self._core.joint_tick(self._i)

    def counts(self, q: float) -> int:
        return self._core.joint_counts(self._i, float(q))

    def next_heartbeat_counter(self) -> int:
        return self._core.joint_next_heartbeat(self._i)


class _DAQView(DAQNode):
    """The DAQ node whose state and sampling run in the compiled core (csrc/daq_node.c).

    Setting `chain` to another sampler (sim_backend.fixture) makes the core call it instead of sampling
    itself; the node's own chain then continues the noise stream where the core left it, and hands the
    rest back when it is set again.
    """

    def __init__(self, core: Any, daq: DAQNode) -> None:  # no super().__init__: no state here
        self._core = core
        self.name, self.node_id = daq.name, daq.node_id
        self._own = daq.chain
        self._chain: Any = daq.chain

    state = property(lambda self: NodeState(self._core.daq()[0]))
    heartbeat_counter = property(lambda self: self._core.daq()[1])
    nmt_refused = property(lambda self: self._core.daq()[2])

    @property
    def chain(self) -> Any:
        return self._chain

    @chain.setter
    def chain(self, value: Any) -> None:
        own = self._own
        if value is own:
            if own._noise:  # the rows the chain did not use go back to the core, in stream order
                self._core.give_noise(np.array(own._noise[::-1], dtype=np.float64))
                own._noise = []
            self._core.set_external(None)
        else:
            if self._chain is own:
                rows = np.frombuffer(self._core.take_noise(), dtype=np.float64).reshape(-1, 2, 6).tolist()
                rows.reverse()  # popped from the end, as LoadCellChain keeps them
                own._noise = rows + own._noise
            self._core.set_external(lambda wrench: value.sample(np.array(wrench)))
        self._chain = value

    def boot(self) -> list[int]:
        return [NodeState(s) for s in self._core.daq_boot()]

    def nmt(self, command: int) -> list[int]:
        return [NodeState(s) for s in self._core.daq_nmt(int(command))]

    def next_heartbeat_counter(self) -> int:
        return self._core.daq_next_heartbeat()

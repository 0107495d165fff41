"""The simulated hardware behind SimRig: the plant, the nodes and their SYNC cycle, in one of two
implementations, and the one factory that picks which (firmware_protocol.cores, component "sim").

`sim_backend.cycle.PythonHardware` is the reference; `sim_backend.compiled.CompiledHardware` the C twin,
frame for frame the same. Both are built from the same parameters (the drives' DriveParameters, the DAQ's
LoadCellChain and its seeded noise, the plant's PlantModel), and the choice is made before either is
built. The Python one runs, and `core` says why, when:
- the C is not built, UARM_PURE_PYTHON is set, `core="python"` or `cores.forcing("python", "sim")`;
- a node hook acts inside the cycle (cfg.faults of a node kind: silent, encoder_jump, sensor_stuck,
  sensor_saturated, drive_fault; or hooks given to SimRig), which only the Python cycle exposes. Frame
  faults (drop, delay, duplicate, reorder, bus_off, estop) act on the frames around the cycle, in SimRig,
  with either;
- the rig is not the one the C models: not 3 joints, a compliant contact (CompliantPlant), τd on other
  than 3 joints, ADC codes wider than DAQ_A's channel fields.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from firmware_protocol import cores
from firmware_protocol.catalogue import CATALOGUE
from rig.config import RigConfig
from rig.sensor.channels import ChannelScale

from .compiled import CompiledHardware
from .cycle import PythonHardware
from .errors import SimError
from .faults import FaultInjector, Frame, NodeHooks
from .frames import NodeFrames
from .nodes.daq import LoadCellChain
from .nodes.joint import DriveParameters
from .power import power_up_pose

# cfg.faults kinds that act through NodeHooks, inside the cycle
NODE_FAULT_KINDS = frozenset({"silent", "encoder_jump", "sensor_stuck", "sensor_saturated", "drive_fault"})


class Hardware(Protocol):
    """What SimRig holds: the frames it takes straight from the bus, and the state it reads."""

    core: str  # "compiled", or "python (why)"
    plant: Any  # a RulePlant (or a CompliantPlant): .state, .state_values, .reset, .t
    joints: Sequence[Any]  # JointNode's attributes and inputs, one per cfg.joints entry
    daq: Any  # DAQNode's
    nodes: dict[int, Any]  # every node by id

    @property
    def syncs(self) -> int: ...  # SYNCs handled

    @property
    def last_counter(self) -> int | None: ...  # the last SYNC's counter

    def take(self, frame_id: int, data: bytes) -> list[Frame] | bool | None:
        """SYNC -> its answers; TORQUE_CMD -> whether it was fresh; None: SimRig's to decode."""
        ...

    def place(self, q1: float) -> None:
        """The arm moved to q1 at rest by a hand (a brake on holds it there from the next SYNC)."""
        ...

    def time_disturbance_from(self, t: float) -> None:
        """τd timed from t (s) on (Disturbance.origin)."""
        ...

    def power_up(self, boot: int, zeros: tuple[float, ...]) -> None:
        """The drives powered up again: the boot count, each drive's count 0 at zeros[i] rad."""
        ...


def declines(cfg: RigConfig, hooks: NodeHooks, faults: FaultInjector | None) -> str | None:
    """Why the C cannot run this rig (a short phrase), or None if it can."""
    if hooks is faults and faults is not None:
        kinds = sorted({r.fault.kind for r in faults.rules} & NODE_FAULT_KINDS)
        if kinds:
            return f"fault injection inside the cycle: {', '.join(kinds)}"
    elif type(hooks) is not NodeHooks:
        return f"node hooks {type(hooks).__name__} act inside the cycle"
    if cfg.n_joints != 3:
        return f"{cfg.n_joints} joints (the C models 3)"
    if cfg.task.constraint is None:
        return "free space (task.constraint null: the C models the arm on the rule only)"
    if cfg.plant.contact.kind != "rigid":
        kind = cfg.plant.contact.kind
        return f"plant CompliantPlant, a {kind} contact (the C models the rigid one)"
    if len(cfg.task.disturbance.amplitudes) != 3:
        return f"a disturbance on {len(cfg.task.disturbance.amplitudes)} joints"
    scale = ChannelScale.from_config(cfg.sensor)
    field = CATALOGUE.spec("DAQ_A").signal("ch_1")
    if scale.min_count < field.raw_min or scale.max_count > field.raw_max:
        return f"ADC codes {scale.min_count}..{scale.max_count} wider than DAQ_A.ch_1"
    return None


def make_hardware(cfg: RigConfig, seed: int, hooks: NodeHooks, faults: FaultInjector | None,
                  frames: NodeFrames, heartbeat_every: int, core: str = "auto") -> Hardware:
    """The C hardware if `core` and the configuration allow it, else the Python reference (its `core`
    says why). `core`: "auto", "compiled" (an error when the C cannot run this rig) or "python"."""
    csim = cores.choose("sim", core, SimError)
    if core == "python":
        why: str | None = "asked for"
    elif csim is None:
        why = cores.automatic("sim").removeprefix("python (").removesuffix(")")
    else:
        why = declines(cfg, hooks, faults)
    if why is not None and core == "compiled":
        raise SimError(f"the compiled simulator cannot run this rig: {why}")
    period = cfg.timing.period
    drives = [DriveParameters.from_config(j, period) for j in cfg.joints]
    pose = power_up_pose(cfg)
    if pose is not None:  # incremental encoders: each drive counts from 0 where the arm powered up
        drives = [dataclasses.replace(d, encoder=dataclasses.replace(d.encoder, zero_offset=float(q)))
                  for d, q in zip(drives, pose, strict=True)]
    seeds = np.random.SeedSequence(seed).spawn(1)  # one stream per random part: adding one moves none
    chain = LoadCellChain(cfg.sensor, cfg.plant.sensor, np.random.default_rng(seeds[0]))
    if why is None:
        hw: Hardware = CompiledHardware(csim, cfg, drives, cfg.sensor.node_id, chain, heartbeat_every)
    else:
        hw = _python(cfg, drives, chain, hooks, faults, frames, heartbeat_every, why)
    if pose is not None:
        hw.place(float(pose[0]))
    return hw


def _python(cfg: RigConfig, drives: list[DriveParameters], chain: LoadCellChain, hooks: NodeHooks,
            faults: FaultInjector | None, frames: NodeFrames, heartbeat_every: int, why: str) -> Hardware:
    # No-op node hooks (NodeHooks itself, or a FaultInjector with no faults: it then only records what
    # the nodes receive) are left out of the cycle: eleven calls and the DAQ sample's arrays, every SYNC.
    idle = type(hooks) is NodeHooks or (hooks is faults and faults is not None and not faults.rules)
    return PythonHardware(cfg, drives, cfg.sensor.node_id, chain, frames, None if idle else hooks,
                          heartbeat_every, f"python ({why})")

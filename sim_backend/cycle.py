"""The simulated hardware in Python: the plant, the nodes and the SYNC cycle (docs/simulator.md), the
readable reference of the compiled one (sim_backend.compiled) and the fallback.

On SYNC(k) the plant steps one period under the torques the drives hold (a braked arm stays where the
brakes bit), then every node samples and answers with counter k; every heartbeat_every SYNCs each node
sends its heartbeat. A TORQUE_CMD hands each drive its slot, fresh if its counter is the last SYNC's.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.errors import ProtocolError
from rig.config import RigConfig

from .compliant import CompliantPlant
from .faults import Frame, NodeHooks
from .frames import NodeFrames, daq_frames
from .free_plant import FreePlant
from .nodes.daq import DAQNode, LoadCellChain
from .nodes.joint import DriveParameters, JointNode
from .plant import ConstrainedPlant, state_slice

_M = codec.messages
_SYNC_ID, _TORQUE_ID = CATALOGUE.frame_id("SYNC"), CATALOGUE.frame_id("TORQUE_CMD")
_DECODE_SYNC, _DECODE_TORQUE = codec.decoder(_SYNC_ID), codec.decoder(_TORQUE_ID)  # what decode() looks up
_ENCODE_ENC_STATE = codec.encoder(_M.ENC_STATE)  # the one message of every joint, every SYNC
_NO_WRENCH = (0.0,) * 6
# A message from the tuple of its fields in order: NamedTuple's own __new__ is a Python call per frame.
_new_message = tuple.__new__


class PythonHardware:
    """The plant, one JointNode per cfg.joints entry, the DAQNode, and their SYNC cycle.

    `cycle_hooks`: the node hooks acting inside the cycle (encoder counts, DAQ samples, drive faults,
    silence), or None when they are no-ops (eleven calls and the DAQ sample's arrays a cycle saved);
    `frames` makes the heartbeats and FAULTs (a silenced node sends none either way).
    """

    def __init__(self, cfg: RigConfig, drives: list[DriveParameters], daq_node_id: int, chain: LoadCellChain,
                 frames: NodeFrames, cycle_hooks: NodeHooks | None, heartbeat_every: int, core: str) -> None:
        self.core = core
        self.period = cfg.timing.period
        if cfg.task.constraint is None:  # the rule taken off: free planar motion (sim_backend.free_plant)
            self.plant = FreePlant(cfg)
        else:
            self.plant = ConstrainedPlant(cfg) if cfg.plant.contact.kind == "rigid" else CompliantPlant(cfg)
        self.joints = [JointNode(d) for d in drives]
        self.daq = DAQNode(daq_node_id, chain)
        self.nodes: dict[int, JointNode | DAQNode] = {j.node_id: j for j in self.joints}
        self.nodes[self.daq.node_id] = self.daq
        self.syncs = 0
        self.last_counter: int | None = None
        self._frames = frames
        self.cycle_hooks = cycle_hooks
        self._heartbeat_every = heartbeat_every
        # where the nodes read the plant's flat state_values (floats: no PlantState of arrays per SYNC)
        self._q_at = state_slice(self.plant.n, "q").start  # joint i's angle is values[_q_at + i]
        self._wrench_at = state_slice(self.plant.n, "wrench")
        self._daq_frames = daq_frames()
        self._held_q1: float | None = None  # q1 where a brake holds the arm, None while it is free

    def take(self, frame_id: int, data: bytes) -> list[Frame] | bool | None:
        """SYNC -> its answers; TORQUE_CMD -> whether it was fresh; None: not one of these (or not a valid
        one: SimRig decodes it, and counts what is wrong)."""
        try:
            if frame_id == _SYNC_ID:
                return self._sync(_DECODE_SYNC(data).counter)
            if frame_id == _TORQUE_ID:
                return self._torque(_DECODE_TORQUE(data))
        except ProtocolError:
            return None
        return None

    def _sync(self, counter: int) -> list[Frame]:
        self._step_plant()
        self.syncs += 1
        self.last_counter = counter
        t = self.syncs * self.period
        values = self.plant.state_values
        hooks, frames = self.cycle_hooks, self._frames
        encode = _ENCODE_ENC_STATE
        q_at = self._q_at
        out: list[Frame] = []
        # enumerate, not zip(..., strict=True): a keyword makes the zip call the slow way, every SYNC
        for i, joint in enumerate(self.joints):
            code = None if hooks is None else hooks.drive_fault(t, joint.node_id)
            if code is not None:
                joint.trip(code)
                out += frames.fault(t, joint, 0)
            elif joint.tick():
                out += frames.fault(t, joint, joint.periods_without_command)
            if hooks is not None and hooks.silent(t, joint.node_id):
                continue
            counts = joint.counts(values[q_at + i])
            if hooks is not None:
                counts = hooks.encoder_counts(t, joint.node_id, counts)
            out.append(encode(joint.enc_state(counts, counter)))
        daq = self.daq
        if hooks is None or not hooks.silent(t, daq.node_id):
            # a braked arm: the brakes take the load
            wrench = _NO_WRENCH if self._held_q1 is not None else values[self._wrench_at]
            if hooks is None:
                c, f = daq.read(wrench)
            else:
                counts, sat = hooks.daq_counts(t, *daq.chain.sample(wrench))
                c = [int(v) for v in np.asarray(counts).tolist()]
                f = [bool(v) for v in np.asarray(sat).tolist()]
            node = daq.node_id
            for make, enc, lo, hi in self._daq_frames:  # the message from its fields in order (_new_message)
                out.append(enc(_new_message(make, (node, *c[lo:hi], *f[lo:hi], counter))))
        if self.syncs % self._heartbeat_every == 0:
            out += frames.all_heartbeats(t, self.nodes.values())
        return out

    def place(self, q1: float) -> None:
        """The arm moved to q1 at rest by a hand, not by the drives (a brake on holds it there)."""
        self.plant.reset(q1, 0.0, t=self.plant.t)
        self._held_q1 = None  # the brakes bite again where it is now

    def time_disturbance_from(self, t: float) -> None:
        """τd timed from t (s) on: the drives were enabled then (Disturbance.origin)."""
        self.plant.disturbance.origin = float(t)

    def power_up(self, boot: int, zeros: tuple[float, ...]) -> None:
        """The drives powered up again: each one's count 0 at zeros[i] (rad); the boot count is in frames."""
        for joint, z in zip(self.joints, zeros, strict=True):
            joint.encoder = dataclasses.replace(joint.encoder, zero_offset=float(z))

    def _step_plant(self) -> None:
        """Advance the plant one period; a braked joint locks the one-DOF arm on the rule."""
        if type(self.plant) is FreePlant and any([j.brake for j in self.joints]):
            self.plant.hold(self.syncs * self.period + self.period)  # every joint stops; time goes on
            return
        if any([j.brake for j in self.joints]):
            if self._held_q1 is None:  # the brakes bite: the arm stops where it is
                self._held_q1 = self.plant.state_values[0]
            # At rest at the held angle; time goes on (the plant's own reset, then its clock set forward).
            self.plant.reset(q1=self._held_q1, dq1=0.0)
            self.plant.t = self.syncs * self.period + self.period  # SimRig.t + period, as the C adds them
            return
        self._held_q1 = None
        self.plant.step(tuple([j.torque for j in self.joints]), self.period)

    def _torque(self, msg: tuple) -> bool:
        fresh = msg.counter == self.last_counter  # never before the first SYNC (None)
        for i, joint in enumerate(self.joints):  # the slots are its first fields
            joint.command(msg[i], fresh)
        return fresh

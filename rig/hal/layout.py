"""Where the config meets the catalogue: which frame ids this rig expects, and what each one means.

Everything the HAL needs to know about the wire is read here from firmware_protocol's catalogue (the
count width, the counter range, the torque slots and their scale), so no layout is declared twice.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from operator import attrgetter

from firmware_protocol.catalogue import CATALOGUE, DAQ_MESSAGES
from firmware_protocol.codec import decoder, encode, messages
from rig.config import RigConfig
from rig.devices.daq import ForceSensorDaq
from rig.devices.encoder import JointEncoder
from rig.devices.motor import MotorDriver
from rig.devices.node import NodeMonitor
from rig.errors import RigError

DAQ_NAME = "daq"


def _fields(names: tuple[str, ...]) -> Callable[[object], tuple]:
    """A getter of these fields of a decoded message, always as a tuple (attrgetter of one name is not)."""
    if len(names) == 1:
        return lambda msg: (getattr(msg, names[0]),)
    return attrgetter(*names)


@dataclass(frozen=True)
class Slot:
    """One expected state frame of a cycle: a joint's ENC_STATE (index = joint) or a DAQ frame."""

    kind: str  # "ENC_STATE" | "DAQ_A" | "DAQ_B"
    index: int
    label: str  # "joint2/ENC_STATE"


class Layout:
    """The frame plan of one configured rig, and the devices that turn its frames into SI values."""

    def __init__(self, cfg: RigConfig) -> None:
        torque = CATALOGUE.spec("TORQUE_CMD")
        slots = torque.slot_signals
        if cfg.n_joints > len(slots):
            raise RigError(
                f"joints: {cfg.n_joints} configured but the catalogue's TORQUE_CMD has {len(slots)} slots"
            )
        self.torque_signals = tuple(s.name for s in slots)
        self.counter_modulo = 1 << CATALOGUE.spec("SYNC").signal("counter").length
        # SYNC(k)'s frame for every counter, encoded once: the counter is all it carries.
        self.sync_frames = tuple(encode(messages.SYNC(counter)) for counter in range(self.counter_modulo))
        self.torque_id = torque.frame_id()
        bits = CATALOGUE.spec("ENC_STATE").signal("count").length
        self.encoders = tuple(JointEncoder(j.encoder, bits) for j in cfg.joints)
        self.drives = tuple(
            MotorDriver(j, newton_metre_per_bit=s.scale, raw_min=s.raw_min, raw_max=s.raw_max)
            for j, s in zip(cfg.joints, slots, strict=False)
        )
        self.daq = ForceSensorDaq(cfg.sensor)
        self.daq_node = NodeMonitor(DAQ_NAME, cfg.sensor.node_id)
        self.nodes: tuple[NodeMonitor, ...] = (*self.drives, self.daq_node)
        self.by_node = {n.node_id: n for n in self.nodes}

        self.expected: dict[int, Slot] = {}
        for i, j in enumerate(cfg.joints):
            self.expected[CATALOGUE.frame_id("ENC_STATE", j.node_id)] = Slot(
                "ENC_STATE", i, f"{j.name}/ENC_STATE"
            )
        for kind in DAQ_MESSAGES:
            fid = CATALOGUE.frame_id(kind, cfg.sensor.node_id)
            self.expected[fid] = Slot(kind, 0, f"{DAQ_NAME}/{kind}")
        # Node frames the HAL acts on outside the cycle's slots: id -> (message name, node monitor).
        self.node_frames: dict[int, tuple[str, NodeMonitor]] = {}
        for node in self.nodes:
            for name in ("HEARTBEAT", "FAULT", "ESTOP"):
                self.node_frames[CATALOGUE.frame_id(name, node.node_id)] = (name, node)
        # The compiled decoder of each expected id, looked up once here rather than per frame.
        self.decoders = {fid: decoder(fid) for fid in self.expected}
        self.daq_ids = tuple(fid for fid, s in self.expected.items() if s.kind != "ENC_STATE")
        # Per DAQ frame (in daq_ids' order): getters of its channels and their saturation flags, which
        # concatenated give channels 1..6 in order (the catalogue checks the ch_k run across the frames).
        channels, flags = CATALOGUE.numbered(DAQ_MESSAGES, "ch"), CATALOGUE.numbered(DAQ_MESSAGES, "sat")
        self.daq_fields = tuple((_fields(ch), _fields(sat)) for ch, sat in zip(channels, flags, strict=True))
        # The joints' slots with their devices, in the order of `expected`: what the HAL walks every cycle.
        self.joint_slots = tuple(
            (fid, s.label, s.index, self.encoders[s.index], self.drives[s.index])
            for fid, s in self.expected.items() if s.kind == "ENC_STATE"
        )

"""The simulated rig's firmware, transport-agnostic and pure: frames in, frames out, no threads, no I/O.

`SimRig` holds the true plant, one JointNode per cfg.joints entry and the DAQNode, and plays the SYNC
cycle (docs/design.md): on SYNC(k) the plant steps one period under the torques the drives hold, then every
node samples and answers with counter k. Simulated time is the number of SYNCs times the period, so the
same config, seed and input frames give the same output frames, bit for bit, on any machine.
Bad frames (unknown id, wrong length, a value outside its table) are counted and ignored, as a node
with a hardware filter and a checked decoder would.
When the compiled core is built and can run the config (sim_backend.compiled), it takes over the nodes, the
plant and the SYNC cycle at construction, frame for frame the same; this code is the reference.
"""

from __future__ import annotations

import operator
from collections import Counter
from collections.abc import Callable

import numpy as np

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.errors import FrameLengthError, ProtocolError, UnknownFrameError
from rig.config import RigConfig

from .compiled import compiled_core
from .compliant import CompliantPlant
from .errors import SimError
from .faults import FaultInjector, Frame, FrameFilter, InboundFilter, NodeHooks
from .free_plant import FreePlant
from .nodes.daq import DAQNode
from .nodes.joint import FaultCode, JointNode, NodeState, wire_count  # noqa: F401 - wire_count: re-exported
from .plant import ConstrainedPlant, state_slice

_M = codec.messages
_SYNC, _TORQUE_CMD, _NMT, _ESTOP = _M.SYNC, _M.TORQUE_CMD, _M.NMT, _M.ESTOP  # what the nodes listen to
_TORQUE_SLOTS = tuple(s.name for s in CATALOGUE.spec("TORQUE_CMD").slot_signals)
if _TORQUE_CMD._fields[: len(_TORQUE_SLOTS)] != _TORQUE_SLOTS:  # a command is read by position
    raise SimError(f"TORQUE_CMD: fields {_TORQUE_CMD._fields} do not start with its slots {_TORQUE_SLOTS}")
_DETAIL_MAX = CATALOGUE.spec("FAULT").signal("detail").raw_max  # a longer count saturates
_DAQ_MESSAGES = ("DAQ_A", "DAQ_B")
_NO_WRENCH = (0.0,) * 6
# A message from the tuple of its fields in order: NamedTuple's own __new__ is a Python call per frame.
_new_message = tuple.__new__
_ENCODE_ENC_STATE = codec.encoder(codec.messages.ENC_STATE)  # the one message of every joint, every SYNC


def _daq_frames() -> tuple[tuple[type, Callable, int, int], ...]:
    """(message, its encoder, lo, hi) per DAQ frame: it carries channels lo..hi-1, as the catalogue's
    ch_k/sat_k say.

    The frames are built positionally (keywords cost ~2 µs a frame), so their field order is checked here.
    """
    channels = CATALOGUE.numbered(_DAQ_MESSAGES, "ch")
    flags = CATALOGUE.numbered(_DAQ_MESSAGES, "sat")
    out, lo = [], 0
    for name, ch, sat in zip(_DAQ_MESSAGES, channels, flags, strict=True):
        fields = CATALOGUE.spec(name).field_names
        if fields != ("node", *ch, *sat, "counter"):
            raise SimError(f"{name}: fields {fields} are not node, its channels, their flags, counter")
        cls = getattr(_M, name)
        out.append((cls, codec.encoder(cls), lo, lo + len(ch)))
        lo += len(ch)
    return tuple(out)


_frame_id = operator.itemgetter(0)  # a sort key in C: no Python call per frame, every SYNC


class SimRig:
    def __init__(
        self,
        cfg: RigConfig,
        seed: int = 0,
        *,
        outgoing: FrameFilter | None = None,
        hooks: NodeHooks | None = None,
        incoming: InboundFilter | None = None,
    ) -> None:
        if cfg.n_joints > len(_TORQUE_SLOTS):
            slots = len(_TORQUE_SLOTS)
            raise SimError(f"joints: {cfg.n_joints} configured, but TORQUE_CMD has only {slots} torque slots")
        self.cfg = cfg
        self.seed = seed
        self._core = None  # the compiled core, when it runs this rig (sim_backend.compiled)
        self.period = cfg.timing.period
        if cfg.task.constraint is None:  # the rule taken off: free planar motion (sim_backend.free_plant)
            self.plant = FreePlant(cfg)
        else:
            self.plant = ConstrainedPlant(cfg) if cfg.plant.contact.kind == "rigid" else CompliantPlant(cfg)
        self.joints = [JointNode(j, self.period) for j in cfg.joints]
        # where the nodes read the plant's flat state_values (floats: no PlantState of arrays per SYNC)
        self._q_at = state_slice(self.plant.n, "q").start  # joint i's angle is values[_q_at + i]
        self._wrench_at = state_slice(self.plant.n, "wrench")
        seeds = np.random.SeedSequence(seed).spawn(1)  # one stream per random part: adding one moves none
        self.daq = DAQNode(cfg.sensor, cfg.plant.sensor, np.random.default_rng(seeds[0]))
        self.nodes: dict[int, JointNode | DAQNode] = {j.node_id: j for j in self.joints}
        self.nodes[self.daq.node_id] = self.daq
        self._daq_frames = _daq_frames()
        self.faults: FaultInjector | None = None  # cfg.faults, and a record of what the nodes received
        if outgoing is None and hooks is None and incoming is None:
            self.faults = FaultInjector(cfg, seed)
            outgoing, hooks, incoming = self.faults.outgoing, self.faults, self.faults.incoming
        self.outgoing = outgoing
        self.incoming = incoming
        self.hooks = hooks if hooks is not None else NodeHooks()
        # No-op node hooks (NodeHooks itself, or a FaultInjector with no faults: it then only records what
        # the nodes receive) are skipped on SYNC: eleven calls and the DAQ sample's arrays, every cycle.
        idle_injector = self.faults is not None and self.hooks is self.faults and not self.faults.rules
        self._hooks_idle = type(self.hooks) is NodeHooks or idle_injector
        self.heartbeat_every = max(1, round(cfg.timing.heartbeat_period_s * cfg.timing.rate_hz))
        self.heartbeat_period_s = cfg.timing.heartbeat_period_s
        self.counters: Counter[str] = Counter()
        self._syncs = 0
        self._last_counter: int | None = None
        self._held_q1: float | None = None  # q1 where a brake holds the arm, None while it is free
        self._sync_since_idle = False
        self._last_sync_wall: float | None = None
        self._last_idle_heartbeat = float("-inf")
        # The compiled core takes over the nodes, the plant and the SYNC cycle if it can run this rig;
        # `core` says which one runs ("compiled", or "python" and why).
        self.core = compiled_core(self)

    @property
    def syncs(self) -> int:
        """SYNCs handled: simulated time is syncs * period."""
        return self._syncs if self._core is None else self._core.syncs

    @property
    def last_counter(self) -> int | None:
        """The last SYNC's counter (None before the first): a TORQUE_CMD with another one is stale."""
        return self._last_counter if self._core is None else self._core.last_counter

    @property
    def t(self) -> float:
        """Simulated time, s: the number of SYNCs handled times the period."""
        return (self._syncs if self._core is None else self._core.syncs) * self.period  # self.syncs

    # --- the three entry points ----------------------------------------------------------------
    def boot(self, now_s: float = 0.0) -> list[Frame]:
        """Power-up: every node announces boot, then ready. Call once when the medium is up."""
        self._last_idle_heartbeat = now_s
        out: list[Frame] = []
        for node in self.nodes.values():
            out += self._heartbeats(node, node.boot())
        return self._send(out)

    def handle(
        self, frame_id: int, data: bytes, *, is_extended: bool = False, is_remote: bool = False
    ) -> list[Frame]:
        """One frame from the bus -> the frames the nodes send in answer (possibly none)."""
        if is_extended or is_remote:
            self.counters["extended" if is_extended else "remote"] += 1  # no node listens to these
            return []
        data = bytes(data)
        if self.incoming is not None and not self.incoming(self.t, frame_id, data):
            return []  # lost on the way (an injected fault)
        if self._core is not None:
            out = self._core.handle(frame_id, data)  # SYNC and TORQUE_CMD; None: not the core's frame
            if out is not None:
                if type(out) is list:  # a SYNC's answers
                    self._sync_since_idle = True
                    return self._send(out)
                return []
        try:
            msg = codec.decode(frame_id, data)
        except UnknownFrameError:
            self.counters["unknown_id"] += 1
            return []
        except FrameLengthError:
            self.counters["bad_length"] += 1
            return []
        except ProtocolError:
            self.counters["bad_value"] += 1
            return []
        kind = type(msg)
        if kind is _SYNC:
            return self._send(self._on_sync(msg.counter))
        if kind is _TORQUE_CMD:
            self._on_torque(msg)
            return []
        if kind is _NMT:
            return self._send(self._on_nmt(int(msg.command), msg.target_node))
        if kind is _ESTOP:
            self.counters["estop"] += 1  # reserved for the safety work; decoded, then ignored
            return []
        self.counters["foreign"] += 1  # another node's traffic: seen on a real bus, not for us
        return []

    def idle(self, now_s: float) -> list[Frame]:
        """Wall-clock heartbeats while no SYNC has been seen for heartbeat_period_s (call it often)."""
        if self._sync_since_idle:
            self._sync_since_idle = False
            self._last_sync_wall = now_s
        period = self.heartbeat_period_s
        if self._last_sync_wall is not None and now_s - self._last_sync_wall < period:
            return []
        if now_s - self._last_idle_heartbeat < period:
            return []
        self._last_idle_heartbeat = now_s
        return self._send(self._all_heartbeats())

    # --- the cycle -----------------------------------------------------------------------------
    def _on_sync(self, counter: int) -> list[Frame]:
        self._step_plant()
        self._syncs += 1
        self._last_counter = counter
        self._sync_since_idle = True
        t = self._syncs * self.period  # self.t
        values = self.plant.state_values
        hooks = None if self._hooks_idle else self.hooks
        encode = _ENCODE_ENC_STATE
        q_at = self._q_at
        out: list[Frame] = []
        # enumerate, not zip(..., strict=True): a keyword makes the zip call the slow way, every SYNC
        for i, joint in enumerate(self.joints):
            code = None if hooks is None else hooks.drive_fault(t, joint.node_id)
            if code is not None:
                joint.trip(code)
                out += self._fault(joint, 0)
            elif joint.tick():
                out += self._fault(joint, joint.periods_without_command)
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
        if self._syncs % self.heartbeat_every == 0:
            out += self._all_heartbeats()
        return out

    def _step_plant(self) -> None:
        """Advance the plant one period; a braked joint locks the one-DOF arm on the rule."""
        if any([j.brake for j in self.joints]) and type(self.plant) is FreePlant:
            self.plant.hold(self.t + self.period)  # every joint stops where it is; time goes on
            return
        if any([j.brake for j in self.joints]):
            if self._held_q1 is None:  # the brakes bite: the arm stops where it is
                self._held_q1 = self.plant.state_values[0]
            # At rest at the held angle; time goes on (the plant's own reset, then its clock set forward).
            self.plant.reset(q1=self._held_q1, dq1=0.0)
            self.plant.t = self.t + self.period
            return
        self._held_q1 = None
        self.plant.step(tuple([j.torque for j in self.joints]), self.period)

    def _on_torque(self, msg: tuple) -> None:
        fresh = msg.counter == self.last_counter  # never before the first SYNC (None)
        if not fresh:
            self.counters["stale_torque"] += 1
        for i, joint in enumerate(self.joints):  # the slots are its first fields
            joint.command(msg[i], fresh)

    def _on_nmt(self, command: int, target: int) -> list[Frame]:
        if target != 0 and target not in self.nodes:
            self.counters["nmt_other_node"] += 1
            return []
        out: list[Frame] = []
        for node_id, node in self.nodes.items():
            if target in (0, node_id):
                out += self._heartbeats(node, node.nmt(command))
        return out

    # --- frames --------------------------------------------------------------------------------
    def _heartbeats(self, node: JointNode | DAQNode, states: list[int]) -> list[Frame]:
        if self.hooks.silent(self.t, node.node_id):
            return []
        beats = [_M.HEARTBEAT(node.node_id, NodeState(s), node.next_heartbeat_counter()) for s in states]
        return [codec.encode(b) for b in beats]

    def _all_heartbeats(self) -> list[Frame]:
        out: list[Frame] = []
        for node in self.nodes.values():
            out += self._heartbeats(node, [node.state])
        return out

    def _fault(self, joint: JointNode, detail: int) -> list[Frame]:
        if self.hooks.silent(self.t, joint.node_id):
            return []
        code = FaultCode(joint.fault_code)
        frame = codec.encode(_M.FAULT(joint.node_id, code, min(detail, _DETAIL_MAX), NodeState.FAULT))
        return [frame, *self._heartbeats(joint, [NodeState.FAULT])]

    def watchdog_trip(self, joint: JointNode, detail: int) -> list[Frame]:
        """A drive's watchdog tripped between SYNCs (the wall-clock one of attach/watchdog.py): its frames."""
        joint.trip(FaultCode.WATCHDOG)
        return self._send(self._fault(joint, detail))

    def _send(self, frames: list[Frame]) -> list[Frame]:
        # Frames queued at one instant leave in arbitration order: the lowest id wins the bus first.
        frames.sort(key=_frame_id)
        return self.outgoing(self.t, frames) if self.outgoing is not None else frames

"""The simulated rig's firmware, transport-agnostic and pure: frames in, frames out, no threads, no I/O.

`SimRig` holds the simulated hardware (sim_backend.hardware: the true plant, one joint node per cfg.joints
entry, the DAQ node, and their SYNC cycle, in Python or in C) and handles everything around it: the
frames it decodes itself (NMT, ESTOP, bad ones), the heartbeats of boot, NMT and idle time, the
injected frame faults, and the arbitration order of each batch (docs/design.md). Simulated time is the
number of SYNCs times the period, so the same config, seed and input frames give the same output frames,
bit for bit, on any machine. Bad frames (unknown id, wrong length, a value outside its table) are counted
and ignored, as a node with a hardware filter and a checked decoder would.
"""

from __future__ import annotations

import operator
from collections import Counter
from typing import Any

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.errors import FrameLengthError, ProtocolError, UnknownFrameError
from rig.config import RigConfig

from .errors import SimError
from .faults import FaultInjector, Frame, FrameFilter, InboundFilter, NodeHooks
from .frames import NodeFrames
from .hardware import Hardware, make_hardware
from .nodes.joint import FaultCode, NmtCommand
from .power import first_boot

_M = codec.messages
_NMT, _ESTOP = _M.NMT, _M.ESTOP  # what SimRig decodes itself (SYNC and TORQUE_CMD: the hardware's)
_TORQUE_SLOTS = tuple(s.name for s in CATALOGUE.spec("TORQUE_CMD").slot_signals)
if _M.TORQUE_CMD._fields[: len(_TORQUE_SLOTS)] != _TORQUE_SLOTS:  # a command is read by position
    raise SimError(f"TORQUE_CMD: fields {_M.TORQUE_CMD._fields} do not start with its slots {_TORQUE_SLOTS}")
_frame_id = operator.itemgetter(0)  # a sort key in C: no Python call per frame, every SYNC


class SimRig:
    """The simulated rig on one bus: `boot`, then `handle` every frame and call `idle` often."""

    def __init__(
        self,
        cfg: RigConfig,
        seed: int = 0,
        *,
        outgoing: FrameFilter | None = None,
        hooks: NodeHooks | None = None,
        incoming: InboundFilter | None = None,
        core: str = "auto",
    ) -> None:
        """Without filters or hooks, cfg.faults injects its faults. `core`: the implementation of the
        hardware, "auto", "compiled" or "python" (sim_backend.hardware)."""
        if cfg.n_joints > len(_TORQUE_SLOTS):
            slots = len(_TORQUE_SLOTS)
            raise SimError(f"joints: {cfg.n_joints} configured, but TORQUE_CMD has only {slots} torque slots")
        self.cfg = cfg
        self.seed = seed
        self.period = cfg.timing.period
        self.faults: FaultInjector | None = None  # cfg.faults, and a record of what the nodes received
        if outgoing is None and hooks is None and incoming is None:
            self.faults = FaultInjector(cfg, seed)
            outgoing, hooks, incoming = self.faults.outgoing, self.faults, self.faults.incoming
        self.outgoing = outgoing
        self.incoming = incoming
        self.hooks = hooks if hooks is not None else NodeHooks()
        self.heartbeat_period_s = cfg.timing.heartbeat_period_s
        self.heartbeat_every = max(1, round(cfg.timing.heartbeat_period_s * cfg.timing.rate_hz))  # SYNCs
        self.counters: Counter[str] = Counter()
        self._frames = NodeFrames(self.hooks, first_boot(cfg))
        self._sync_since_idle = False
        self._last_sync_wall: float | None = None
        self._last_idle_heartbeat = float("-inf")
        # The plant, the nodes and the SYNC cycle, in C or in Python; `core` says which ("compiled", or
        # "python" and why).
        self.hardware: Hardware = make_hardware(cfg, seed, self.hooks, self.faults, self._frames,
                                                self.heartbeat_every, core)
        self.core = self.hardware.core
        hw = self.hardware
        self.plant, self.joints, self.daq, self.nodes = hw.plant, hw.joints, hw.daq, hw.nodes
        self._take = hw.take

    @property
    def syncs(self) -> int:
        """SYNCs handled: simulated time is syncs * period."""
        return self.hardware.syncs

    @property
    def last_counter(self) -> int | None:
        """The last SYNC's counter (None before the first): a TORQUE_CMD with another one is stale."""
        return self.hardware.last_counter

    @property
    def t(self) -> float:
        """Simulated time, s: the number of SYNCs handled times the period."""
        return self.hardware.syncs * self.period

    # --- the three entry points ----------------------------------------------------------------
    def boot(self, now_s: float = 0.0) -> list[Frame]:
        """Power-up: every node announces boot, then ready. Call once when the medium is up."""
        self._last_idle_heartbeat = now_s
        out: list[Frame] = []
        for node in self.nodes.values():
            out += self._frames.heartbeats(self.t, node, node.boot())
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
        out = self._take(frame_id, data)  # SYNC and TORQUE_CMD; None: not the hardware's to take
        if out is not None:
            if type(out) is list:  # a SYNC's answers
                self._sync_since_idle = True
                return self._send(out)
            if not out:
                self.counters["stale_torque"] += 1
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
        if kind is _NMT:
            return self._send(self._on_nmt(int(msg.command), msg.target_node))
        if kind is _ESTOP:
            self.counters["estop"] += 1  # no node acts on another's ESTOP: decoded, counted, ignored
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
        return self._send(self._frames.all_heartbeats(self.t, self.nodes.values()))

    # --- simulation events: what a lab does to the rig between runs ----------------------------
    @property
    def boot_count(self) -> int:
        """HEARTBEAT.boot: the nodes' power-ups (1 at the first), modulo 256 with 0 skipped."""
        return self._frames.boot

    def place(self, where: str | float) -> None:
        """Put the arm by hand at a mark on the rule ("start", "end", or metres along it), at rest. The
        counts follow the true angle, as a quadrature counter follows a hand."""
        from rig.model.rule_pose import pose_at

        self.hardware.place(float(pose_at(self.cfg, where, self.plant.constraint)[0]))

    def power_cycle(self, now_s: float = 0.0) -> list[Frame]:
        """Every node loses power and comes back: the arm stays where it is (braked), each drive counts
        from 0 there, the boot count goes up by one; the frames of the boot (boot, then ready)."""
        from .power import next_boot

        q = [float(v) for v in self.plant.state.q]
        self._frames.boot = next_boot(self._frames.boot)
        self.hardware.power_up(self._frames.boot, tuple(q))
        self.hardware.place(q[0])
        return self.boot(now_s)

    # --- what SimRig answers itself ----------------------------------------------------------------
    def _on_nmt(self, command: int, target: int) -> list[Frame]:
        if target != 0 and target not in self.nodes:
            self.counters["nmt_other_node"] += 1
            return []
        out: list[Frame] = []
        if command == NmtCommand.ENABLE and (target == 0 or any(j.node_id == target for j in self.joints)):
            # τd is the experiment's, timed from its t = 0: the drives' enable (a second run on a rig that
            # persists, or one after the return to the start, meets the same disturbance as the first)
            self.hardware.time_disturbance_from(self.t)
        for node_id, node in self.nodes.items():
            if target in (0, node_id):
                out += self._frames.heartbeats(self.t, node, node.nmt(command))
        return out

    def watchdog_trip(self, joint: Any, detail: int) -> list[Frame]:
        """Joint `joint` (of self.joints): its watchdog tripped between SYNCs (the wall-clock one of
        attach/watchdog.py). Its frames."""
        return self.trip(joint, FaultCode.WATCHDOG, detail)

    def trip(self, joint: Any, code: int, detail: int = 0) -> list[Frame]:
        """Fault one drive (of self.joints) between SYNCs: zero torque, brake on, disabled. Its FAULT and
        heartbeat."""
        joint.trip(code)
        return self._send(self._frames.fault(self.t, joint, detail))

    def _send(self, frames: list[Frame]) -> list[Frame]:
        # Frames queued at one instant leave in arbitration order: the lowest id wins the bus first.
        frames.sort(key=_frame_id)
        return self.outgoing(self.t, frames) if self.outgoing is not None else frames

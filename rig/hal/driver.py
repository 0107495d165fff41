"""`Rig`: the lab rig (or the simulated one: the HAL cannot tell) behind a ros2_control-style lifecycle.

    unconfigured --configure()--> inactive --activate()--> active --deactivate()--> inactive --close()

configure waits for every configured node's heartbeat; activate clears faults, enables the drives and
releases the brakes (or, sensor only, enables the DAQ and keeps the drives disabled and braked); cycle()
runs one SYNC cycle and returns one immutable RigState; write() sends the torques answering that cycle;
deactivate sends zero torque, brakes on and disable, always all three. Used as a context manager,
deactivate and the transport's close run on every way out (exceptions, Ctrl-C).

Every frame that is not what the cycle expects (unknown id, a node that is not configured, wrong length,
another cycle's counter, a duplicate) is counted and dropped: bad input never raises mid-cycle.
"""

from __future__ import annotations

import enum
import logging
import math
import time

import numpy as np

from firmware_protocol.codec import NmtCommand, NodeState, decode, encode, messages
from firmware_protocol.errors import ProtocolError
from rig.clock import Clock, WallClock
from rig.config import RigConfig
from rig.devices.daq import DaqReading
from rig.devices.node import EstopRecord, FaultRecord, NodeMonitor
from rig.errors import RigError
from rig.transport import Transport

from .compiled import make_hal
from .layout import Layout
from .state import FrameCounts, NodeStatus, RigState, build

log = logging.getLogger(__name__)

_new = tuple.__new__  # a NamedTuple from a tuple without its classmethod _make (a Python call each)
_INF = math.inf
_OPERATIONAL, _FAULT = NodeState.OPERATIONAL, NodeState.FAULT
# Before the DAQ's first complete cycle: no codes, no forces (NaN), nothing saturated; read-only, shared.
_NO_DAQ = DaqReading(*(_a.setflags(write=False) or _a for _a in (
    np.zeros(6, dtype=np.int64), np.full(6, np.nan), np.full(6, np.nan), np.zeros(6, dtype=bool))), False)
_TORQUE_FIELDS = messages.TORQUE_CMD._fields
_COUNTER_AT = _TORQUE_FIELDS.index("counter")


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class Lifecycle(enum.StrEnum):
    """ros2_control's states; a str, so `rig.lifecycle == "active"` reads as it always did."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FINALIZED = "finalized"


class _Collection:
    """What one cycle gathers while its frames come in: the expected ids still pending, the fresh
    state frames by id, the stale ones by label, and the node events (FAULT, ESTOP)."""

    __slots__ = ("counter", "pending", "got", "stale", "faults", "estops")

    def __init__(self, counter: int | None, expected: dict | tuple = ()) -> None:
        self.counter = counter
        self.pending = set(expected)
        self.got: dict[int, tuple] = {}
        self.stale: list[str] = []
        self.faults: list[FaultRecord] = []
        self.estops: list[EstopRecord] = []


class Rig:
    def __init__(
        self, cfg: RigConfig, transport: Transport, *, clock: Clock | None = None, core: str = "auto"
    ) -> None:
        """`clock` defaults to a WallClock (the real rig); pass rig.clock.LockstepClock for the simulation.
        `core` picks the data path of the state frames: "auto" (the compiled one when rig._chal is built,
        takes this layout and UARM_PURE_PYTHON is not set), "compiled" or "python" (the reference);
        `self.core` says which one runs, and why Python if it is Python."""
        self.cfg = cfg
        self.transport = transport
        self.clock: Clock = clock if clock is not None else WallClock(cfg.timing)
        # In lockstep the answers are computed, not timed: one already queued when the wait bound passed
        # (the host descheduled for longer than it) still belongs to its cycle, so a loaded machine cannot
        # change a run. On the wall clock the deadline is the deadline.
        self._drain_late = bool(getattr(self.clock, "drains_late", False))
        self._w = Layout(cfg)
        self._torque_at = tuple(_TORQUE_FIELDS.index(name) for name in self._w.torque_signals)
        self._hal, self.core = make_hal(self._w, core)  # None: the Python reference below runs
        # expected (id, label) in the order RigState.missing names them: the joints, then the DAQ frames
        self._labels = tuple((fid, s.label) for fid, s in self._w.expected.items())
        self.lifecycle = Lifecycle.UNCONFIGURED
        self._k = 0
        self._t = 0.0
        self._counter: int | None = None  # the counter of the last SYNC sent
        self._drives_on = True  # False after activate(drives=False): sensor only, write() refuses
        self._totals = dict.fromkeys(FrameCounts.__dataclass_fields__, 0)
        n = cfg.n_joints
        self._q = [math.nan] * n
        self._counts = [0] * n
        self._totals_key: dict = {}
        self._totals_obj = FrameCounts()
        self._daq = None  # last complete DaqReading
        self._events = _Collection(None)  # where node events land outside a cycle (configure, activate)

    # ---- lifecycle -----------------------------------------------------------------------------------

    def configure(self) -> None:
        """Wait for a heartbeat from every configured node; name the silent ones if any stay silent."""
        self._require(Lifecycle.UNCONFIGURED, "configure")
        timeout = self.cfg.timing.configure_timeout_s
        silent = self._wait(lambda n: n.heartbeat_t is not None, timeout)
        if silent:
            names = ", ".join(n.label for n in silent)
            raise RigError(
                f"configure: no heartbeat within {timeout} s from {names} on {self.transport.name}"
            )
        self.lifecycle = Lifecycle.INACTIVE

    def activate(self, drives: bool = True) -> None:
        """Clear faults, enable every configured node, release the brakes; wait until all are operational.

        drives=False is sensor only (calibration, with no supervisor running): the DAQ alone is enabled,
        each drive is sent disable and brake_on, and write() refuses to send torque. The joints still
        answer SYNC, so cycle() works the same.
        """
        self._require(Lifecycle.INACTIVE, "activate")
        for e in self._w.encoders:
            e.reset()
        if self._hal is not None:
            self._hal.reset()
        self._k, self._t, self._counter = 0, 0.0, None
        self._drives_on = drives
        for node in self._w.nodes:  # heartbeats seen so far happened at or before the new t = 0
            if node.heartbeat_t is not None:
                node.heartbeat_t = min(node.heartbeat_t, 0.0)
        arm = (NmtCommand.CLEAR_FAULT, NmtCommand.ENABLE, NmtCommand.BRAKE_OFF)
        for d in self._w.drives:
            for cmd in arm if drives else (NmtCommand.DISABLE, NmtCommand.BRAKE_ON):
                self._send(messages.NMT(command=cmd, target_node=d.node_id))
        daq = self._w.daq_node
        self._send(messages.NMT(command=NmtCommand.ENABLE, target_node=daq.node_id))
        timeout = self.cfg.timing.configure_timeout_s
        late = self._wait(lambda n: n.state == NodeState.OPERATIONAL or not (drives or n is daq), timeout)
        if late:
            names = ", ".join(f"{n.label} in state {_state_name(n.state)}" for n in late)
            self._safe_state()
            raise RigError(f"activate: not operational within {timeout} s: {names}")
        self.clock.start()
        self.lifecycle = Lifecycle.ACTIVE

    def boots(self) -> dict[str, int | None]:
        """Each configured node's HEARTBEAT.boot by name (None: no heartbeat with one seen yet)."""
        return {n.name: n.boot for n in self._w.nodes}

    def deactivate(self) -> None:
        """Zero torque, brakes on, drives disabled: all three are sent whatever fails in between."""
        self._safe_state()
        if self.lifecycle == Lifecycle.ACTIVE:
            self.lifecycle = Lifecycle.INACTIVE

    def close(self) -> None:
        """Deactivate (if the transport is still open) and close the transport."""
        try:
            if self.lifecycle in (Lifecycle.INACTIVE, Lifecycle.ACTIVE) and not self.transport.closed:
                self.deactivate()
        finally:
            self.lifecycle = Lifecycle.FINALIZED
            self.transport.close()

    def __enter__(self) -> Rig:
        return self

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        try:
            if not self.transport.closed:
                self._safe_state()
        except BaseException as err:
            if exc is None:
                raise
            log.error("safe state after %r failed: %r", exc, err)
        finally:
            self.lifecycle = Lifecycle.FINALIZED
            self.transport.close()

    # ---- the cycle -----------------------------------------------------------------------------------

    def cycle(self) -> RigState:
        """One SYNC cycle: send SYNC(k), collect this counter's frames by the deadline, return the state."""
        self._require(Lifecycle.ACTIVE, "cycle")
        k = self._k
        if k == 0:  # cycle 0 is due when it is asked for, not at activate (the caller may set up between)
            self.clock.start()
        t = self.clock.begin(k)
        self._t = t
        counter = k % self._w.counter_modulo
        self.transport.send(*self._w.sync_frames[counter])
        self._counter = counter
        c = self._events = _Collection(counter, self._w.expected)
        pending, dispatch, hal = c.pending, self._dispatch, self._hal
        incoming = self._incoming(self.clock.deadline(), pending)
        if hal is None:  # the reference
            got, decoders = c.got, self._w.decoders
            for fid, data, _ in incoming:
                if fid in pending:  # the common case, inline: a fresh state frame of this cycle
                    try:
                        msg = decoders[fid](data)
                    except ProtocolError:
                        self._totals["bad"] += 1
                        continue
                    if msg.counter == counter:
                        pending.discard(fid)
                        got[fid] = msg
                        continue
                dispatch(fid, data, c)  # everything else, counted and acted on as _dispatch says
        else:  # compiled: the C takes exactly the frames the inline case above takes, and nothing else
            take = hal.take
            hal.begin(counter)
            for fid, data, _ in incoming:
                if take(fid, data):
                    pending.discard(fid)
                else:
                    dispatch(fid, data, c)
        self._k = k + 1
        return self._state(k, t, c)

    def _incoming(self, deadline: float, pending: set[int]):
        """This cycle's frames as they come, until none is pending or the deadline has passed (in lockstep,
        until nothing more is queued by then)."""
        recv, drain, monotonic = self.transport.recv, self._drain_late, time.monotonic
        while pending:
            remaining = deadline - monotonic()
            if remaining <= 0.0:
                if not drain:
                    return
                remaining = 0.0  # lockstep: take what is already queued, then stop
            frame = recv(remaining)
            if frame is None:
                return
            yield frame

    def write(self, torques: np.ndarray) -> None:
        """Send ONE TORQUE_CMD answering the last cycle (slot i = cfg.joints[i]); refuses non-finite ones."""
        self._require(Lifecycle.ACTIVE, "write")
        if not self._drives_on:
            raise RigError("write: the rig was activated sensor only (drives disabled, brakes on); "
                           "no torque is sent")
        if self._counter is None:
            raise RigError("write: no cycle has run since activate; call cycle() first")
        hal = self._hal
        if hal is not None:  # the C takes finite floats (tuple, list, float64 array); the rest goes below
            payload = hal.torque(torques, self._counter)
            if payload is not None:
                clamped = hal.clamped
                if clamped:  # as MotorDriver.command counts them
                    for i, d in enumerate(self._w.drives):
                        d.clamps += clamped >> i & 1
                    self._count_clamps()
                self.transport.send(self._w.torque_id, payload)
                return
        drives = self._w.drives
        n = len(drives)
        if type(torques) is tuple and len(torques) == n and all([type(v) is float for v in torques]):
            values = list(torques)  # the supervisor's clamped command: no array round trip
        else:
            tau = np.asarray(torques, dtype=float)
            if tau.shape != (n,):
                raise RigError(f"write: expected {n} torques (one per joint), got shape {tau.shape}")
            values = tau.tolist()
        bad = [d.label for d, v in zip(drives, values, strict=True) if not math.isfinite(v)]
        if bad:
            raise RigError(
                f"write: non-finite torque for {', '.join(bad)} at cycle {self._k - 1}; nothing sent"
            )
        try:
            command = self._torque_cmd([d.command(v) * d.scale for d, v in zip(drives, values, strict=True)])
        finally:  # the clamps counted before a drive's command raised (an overflowing torque) count too
            self._count_clamps()
        self._send(command)

    # ---- internals -----------------------------------------------------------------------------------

    def _count_clamps(self) -> None:
        """FrameCounts.torque_clamps: the drives' own counts, summed where a command may have added one."""
        self._totals["torque_clamps"] = sum([d.clamps for d in self._w.drives])

    def _torque_cmd(self, values: list[float]) -> tuple:
        """TORQUE_CMD: values in the first torque slots, 0.0 in the rest, the last SYNC's counter."""
        fields = [0.0] * len(_TORQUE_FIELDS)  # positional: keywords cost more, every cycle
        for at, v in zip(self._torque_at, values, strict=False):
            fields[at] = v
        fields[_COUNTER_AT] = self._counter or 0
        return _new(messages.TORQUE_CMD, fields)

    def _send(self, message: tuple) -> None:
        self.transport.send(*encode(message))

    def _safe_state(self) -> None:
        """Broadcast (node 0 = all): zero torque, brake_on, disable. Each is sent even if one before fails."""
        first: BaseException | None = None
        n = len(self._w.torque_signals)
        for message in (
            self._torque_cmd([0.0] * n),
            messages.NMT(command=NmtCommand.BRAKE_ON, target_node=0),
            messages.NMT(command=NmtCommand.DISABLE, target_node=0),
        ):
            try:
                self._send(message)
            except BaseException as exc:  # a Ctrl-C or a dead bus must not skip the next safety frame
                first = first or exc
        if first is not None:
            raise first

    def _require(self, lifecycle: Lifecycle, what: str) -> None:
        if self.lifecycle != lifecycle:
            raise RigError(f"{what}() needs the rig {lifecycle}, but it is {self.lifecycle}")

    def _wait(self, done, timeout: float) -> list[NodeMonitor]:
        """Handle frames until done(node) holds for every node or `timeout` s pass; return the rest."""
        end = time.monotonic() + timeout
        nodes = self._w.nodes
        while True:
            left = [n for n in nodes if not done(n)]
            remaining = end - time.monotonic()
            if not left or remaining <= 0.0:
                return left
            frame = self.transport.recv(remaining)
            if frame is not None:
                self._dispatch(frame.id, frame.data, self._events)

    def _dispatch(self, fid: int, data: bytes, c: _Collection) -> None:
        totals = self._totals
        slot = self._w.expected.get(fid)
        if slot is not None:
            try:
                msg = decode(fid, data)
            except ProtocolError:
                totals["bad"] += 1
                return
            if msg.counter != c.counter:
                totals["stale"] += 1
                c.stale.append(slot.label)
            elif fid in c.pending:
                c.pending.discard(fid)
                c.got[fid] = msg
            else:
                totals["duplicate"] += 1
            return
        entry = self._w.node_frames.get(fid)
        if entry is None:  # not the catalogue's, a node not configured, or a host-bound frame
            totals["unknown"] += 1
            return
        try:
            msg = decode(fid, data)
        except ProtocolError:
            totals["bad"] += 1
            return
        name, node = entry
        if name == "HEARTBEAT":
            node.on_heartbeat(msg.state, self._t, msg.boot)
        elif name == "FAULT":
            record = FaultRecord(node.name, node.node_id, msg.fault_code, msg.detail, msg.node_state, self._t)
            node.on_fault(record)
            node.state = msg.node_state
            totals["faults"] += 1
            c.faults.append(record)
            log.warning("%s", record)
        elif name == "ESTOP":  # acted on by rig.safety, which trips on an asserted one
            record = EstopRecord(node.name, node.node_id, bool(msg.asserted), msg.source, self._t)
            c.estops.append(record)
            log.warning(
                "%s (node %d) ESTOP asserted=%s source %s", node.name, node.node_id, msg.asserted, msg.source
            )

    def _state(self, k: int, t: float, c: _Collection) -> RigState:
        if self._hal is None:
            q, counts, daq, wrench_valid, missing = self._measured(c)
        else:
            q, counts, daq, wrench_valid, missing = self._measured_compiled(c)
        clock = self.clock
        return build(RigState, {
            "cycle": k, "t": t, "counter": c.counter, "q": q, "counts": counts, "daq_counts": daq[0],
            "forces": daq[1], "wrench": daq[2], "wrench_valid": wrench_valid, "saturated": daq[3],
            "nodes": self._node_statuses(t), "missing": tuple(missing), "stale": tuple(c.stale),
            "faults": tuple(c.faults), "estops": tuple(c.estops),
            "totals": self._frame_counts(len(missing)),
            "overruns": clock.overruns, "late": getattr(clock, "late", 0.0),
        })

    def _measured_compiled(self, c: _Collection) -> tuple:
        """_measured by rig._chal: the same values, the same read-only arrays, bit for bit."""
        hal = self._hal
        q, counts, daq, changed = hal.finish()
        if changed:  # a drive's status bits differ from the last ones it was told
            for drive, bits in zip(self._w.drives, hal.status(), strict=True):
                if changed & 1:
                    drive.on_status(*bits)
                changed >>= 1
        pending = c.pending
        missing = [label for fid, label in self._labels if fid in pending] if pending else []
        if daq is not None:
            self._daq = daq
            return q, counts, daq, daq[4], missing
        return q, counts, self._daq or _NO_DAQ, False, missing

    def _measured(self, c: _Collection) -> tuple:
        """(q, counts, DAQ reading, wrench valid, missing labels) of the frames the cycle got; the
        reference of the compiled path."""
        w = self._w
        got = c.got
        q, counts = self._q, self._counts  # plain lists: the last value of each joint, held when missing
        missing: list[str] = []
        for fid, label, i, encoder, drive in w.joint_slots:
            msg = got.get(fid)
            if msg is None:
                missing.append(label)
                continue
            counts[i], q[i] = encoder.update(msg.count)
            drive.on_status(msg.enabled, msg.brake_engaged, msg.fault, msg.watchdog_tripped)
        frames = [got.get(fid) for fid in w.daq_ids]
        if None not in frames:
            channels: tuple = ()
            saturated: tuple = ()
            for m, (ch, sat) in zip(frames, w.daq_fields, strict=True):
                channels += ch(m)
                saturated += sat(m)
            self._daq = daq = w.daq.convert(channels, saturated)
            wrench_valid = daq.valid
        else:
            missing.extend([w.expected[fid].label for fid, m in zip(w.daq_ids, frames, strict=True)
                            if m is None])
            daq = self._daq
            wrench_valid = False
        q_arr, counts_arr = _frozen(np.array(q)), _frozen(np.array(counts, dtype=np.int64))
        return q_arr, counts_arr, daq or _NO_DAQ, wrench_valid, missing

    def _frame_counts(self, missing: int) -> FrameCounts:
        """The running totals; the last cycle's object again when nothing changed (it is immutable)."""
        totals = self._totals
        if missing:
            totals["missing"] += missing
        # the transport's own counters, read in place (its `stats` property copies them): every key but
        # these three counts a dropped frame (error frames, CRC failures...)
        counts = self.transport._counts
        get = counts.get
        totals["bus_errors"] = (sum(counts.values()) - get("sent", 0) - get("received", 0)
                                - get("bytes_discarded", 0))
        if totals != self._totals_key:  # torque_clamps is kept by write()
            self._totals_key = dict(totals)
            self._totals_obj = build(FrameCounts, totals)
        return self._totals_obj

    def _node_statuses(self, t: float) -> tuple[NodeStatus, ...]:
        """Each node's NodeStatus at t: a drive's status bits, or the DAQ's heartbeat state (it has no
        brake and no watchdog of its own). The age as NodeMonitor.heartbeat_age computes it, inline."""
        statuses = [_new(NodeStatus, (n.name, n.node_id, n.state, n.enabled, n.brake, n.fault, n.watchdog,
                                      _INF if n.heartbeat_t is None else t - n.heartbeat_t, n.last_fault))
                    for n in self._w.drives]
        d = self._w.daq_node
        state = d.state
        age = _INF if d.heartbeat_t is None else t - d.heartbeat_t
        statuses.append(_new(NodeStatus, (d.name, d.node_id, state, state == _OPERATIONAL, False,
                                          state == _FAULT, False, age, d.last_fault)))
        return tuple(statuses)


def _state_name(state: int | None) -> str:
    return "unknown (no heartbeat)" if state is None else getattr(state, "name", str(state)).lower()

"""Fault injection into the simulated rig: the seam, and `FaultInjector` that drives it from cfg.faults.

Three places, each called with the simulated time t (s, SYNCs handled x period):
- a `FrameFilter` sees every batch of frames the rig is about to send and returns what really goes out:
  drop, delay (keep and return later), duplicate, reorder, inject (an ESTOP), or bus-off (nothing);
- an `InboundFilter` sees every frame from the host before the nodes do: it may lose it (bus-off, drops
  towards the nodes) and records what the nodes really received (the safe-state tests read that);
- `NodeHooks` see each node's measurement before it is encoded and may silence a node, make an
  encoder jump, hold a DAQ channel stuck or saturated, or order a drive fault at t.
Random faults draw from their own seeded stream, and only once the cycle runs (t > 0): the wall-clock
heartbeats before the first SYNC vary in number from run to run and must not move the stream.
"""

from __future__ import annotations

from collections import Counter, deque
from typing import TYPE_CHECKING, Protocol

import numpy as np

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import encode, messages
from rig.sensor.channels import ChannelScale

if TYPE_CHECKING:
    from rig.config import RigConfig

Frame = tuple[int, bytes]
FAULT_STREAM = 0xFA017  # mixed into the seed: the faults' randomness is a stream of its own
_FRAME_KINDS = ("drop", "delay", "duplicate", "reorder")
_IDS = CATALOGUE.frame_ids()
_SYNC_ID = CATALOGUE.frame_id("SYNC")
RECORDED = 20_000  # inbound frames kept: 10 s of SYNC + TORQUE_CMD at 1 kHz


class FrameFilter(Protocol):
    def __call__(self, t: float, frames: list[Frame]) -> list[Frame]: ...


class InboundFilter(Protocol):
    def __call__(self, t: float, frame_id: int, data: bytes) -> bool: ...


class NodeHooks:
    """No-op hooks: every method returns its input unchanged. Subclass to inject a fault."""

    def silent(self, t: float, node_id: int) -> bool:
        """True: the node neither answers nor heartbeats (it still hears the bus)."""
        return False

    def encoder_counts(self, t: float, node_id: int, counts: int) -> int:
        return counts

    def daq_counts(
        self, t: float, counts: np.ndarray, saturated: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        return counts, saturated

    def drive_fault(self, t: float, node_id: int) -> int | None:
        """A FaultCode to trip the drive with now, or None."""
        return None


def _active(fault, t: float) -> bool:
    return t >= fault.after and (fault.until is None or t < fault.until)


class _Rule:
    """One frame-level fault with its node resolved, its message matched by name, and when it first acted."""

    def __init__(self, fault, node: int | None) -> None:
        self.fault = fault
        self.node = node
        self.first_t: float | None = None

    def matches(self, t: float, frame_id: int, to_host: bool) -> bool:
        f = self.fault
        if not _active(f, t):
            return False
        if f.direction != "both" and (f.direction == "to_host") != to_host:
            return False
        if f.node is None and f.frame is None:
            return True
        entry = _IDS.get(frame_id)
        if entry is None:
            return False
        spec, node = entry
        return (f.frame is None or spec.name == f.frame) and (self.node is None or node == self.node)


class FaultInjector(NodeHooks):
    """Every fault of cfg.faults as filters and hooks for SimRig; with none it only records the inbound."""

    def __init__(self, cfg: RigConfig, seed: int = 0) -> None:
        from rig.config.root import resolve_node

        self.period = cfg.timing.period
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, FAULT_STREAM]))
        self.counts: Counter[str] = Counter()  # what each kind did: dropped, delayed, duplicated...
        # (t, id, data) of the frames the nodes got, the last RECORDED of them (a sim may run for hours)
        self.received: deque[tuple[float, int, bytes]] = deque(maxlen=RECORDED)
        self.rules: list[_Rule] = []
        for f in cfg.faults:
            node = getattr(f, "node", None)
            self.rules.append(_Rule(f, None if node is None else resolve_node(cfg, node)))
        by_kind: dict[str, list[_Rule]] = {}
        for rule in self.rules:
            by_kind.setdefault(rule.fault.kind, []).append(rule)
        self._frame_rules = [r for r in self.rules if r.fault.kind in _FRAME_KINDS]
        self._of = by_kind
        self._delayed: list[tuple[int, Frame]] = []  # (release at this SYNC count, frame)
        self._stuck_last: dict[int, int] = {}  # channel index -> its last code before the fault
        self._tripped: set[int] = set()  # drive-fault rules already fired (by index)
        self._estopped: set[int] = set()
        self._mute = False  # the next answer belongs to a SYNC that was lost
        adc = ChannelScale.from_config(cfg.sensor)
        self._code_min, self._code_max = adc.min_count, adc.max_count  # the rails of a saturated channel

    def rule_for(self, kind: str) -> _Rule:
        """The first configured fault of `kind` (tests read its first_t)."""
        return self._of[kind][0]

    # --- frames ------------------------------------------------------------------------------------
    def _hit(self, rule: _Rule, t: float) -> bool:
        rate = rule.fault.rate
        if rate >= 1.0:
            return True
        if rate <= 0.0 or t <= 0.0:
            return False
        return bool(self.rng.random() < rate)

    def _acted(self, rule: _Rule, t: float, what: str, frame_id: int | None = None) -> None:
        self.counts[what] += 1
        if frame_id is not None and frame_id in _IDS:  # per message too: "dropped ENC_STATE"
            self.counts[f"{what} {_IDS[frame_id][0].name}"] += 1
        if rule.first_t is None:
            rule.first_t = t

    def outgoing(self, t: float, frames: list[Frame]) -> list[Frame]:
        """The batch the nodes send at t, after the faults (a FrameFilter)."""
        if not self.rules:  # nothing to inject (the usual run): the batch as it is, at no cost
            return frames
        if self._mute:  # the answer to a SYNC the nodes never heard
            self._mute = False
            return []
        for rule in self._of.get("bus_off", ()):
            if _active(rule.fault, t):
                self._acted(rule, t, "lost_to_host")
                return []
        syncs = round(t / self.period)
        out = self._estops(t)
        due: list[Frame] = []
        if self._delayed:  # released after this batch, and not filtered a second time
            due = [f for at, f in self._delayed if at <= syncs]
            self._delayed = [(at, f) for at, f in self._delayed if at > syncs]
        if not self._frame_rules:
            return out + frames + due
        reordered: list[int] = []
        for frame in frames:
            copies = [frame]
            for rule in self._frame_rules:
                if not rule.matches(t, frame[0], True) or not self._hit(rule, t):
                    continue
                kind = rule.fault.kind
                if kind == "drop":
                    self._acted(rule, t, "dropped", frame[0])
                    copies = []
                    break
                if kind == "delay":
                    self._acted(rule, t, "delayed", frame[0])
                    self._delayed.append((syncs + rule.fault.cycles, frame))
                    copies = []
                    break
                if kind == "duplicate":
                    self._acted(rule, t, "duplicated", frame[0])
                    copies = [frame, frame]
                elif kind == "reorder":
                    self._acted(rule, t, "reordered", frame[0])
                    reordered.append(len(out))
            out += copies
        if len(reordered) > 1:  # the marked frames leave in reverse order, the others stay in place
            picked = [out[i] for i in reordered]
            for i, frame in zip(reordered, reversed(picked), strict=True):
                out[i] = frame
        return out + due

    def _estops(self, t: float) -> list[Frame]:
        out: list[Frame] = []
        for i, rule in enumerate(self._of.get("estop", ())):
            if i not in self._estopped and _active(rule.fault, t) and t > 0.0:
                self._estopped.add(i)
                self._acted(rule, t, "estop")
                source = CATALOGUE.enums["EstopSource"][rule.fault.source.upper()]
                out.append(encode(messages.ESTOP(node=rule.node, asserted=True, source=source)))
        return out

    def incoming(self, t: float, frame_id: int, data: bytes) -> bool:
        """Deliver this host frame to the nodes? Records it when delivered (an InboundFilter).

        A lost SYNC still lets the cycle pass for the nodes (the plant moves, the watchdogs count, as a
        node's own clock would) but nobody answers it: in the simulation the SYNC is the clock.
        """
        if not self.rules:
            self.received.append((t, frame_id, bytes(data)))
            return True
        lost = None
        for rule in self._of.get("bus_off", ()):
            if _active(rule.fault, t):
                lost = rule
                break
        else:
            for rule in self._of.get("drop", ()):
                if rule.matches(t, frame_id, False) and self._hit(rule, t):
                    lost = rule
                    break
        if lost is None:
            self.received.append((t, frame_id, bytes(data)))
            return True
        self._acted(lost, t, "lost_to_nodes", frame_id)
        if frame_id == _SYNC_ID:
            self._mute = True
            return True
        return False

    def corrupt(self, t: float, data: bytes) -> bytes:
        """The bytes a serial attachment is about to write, each flipped with the fault's rate."""
        rules = [r for r in self._of.get("corrupt", ()) if _active(r.fault, t)]
        if not rules or t <= 0.0 or not data:
            return data
        out = np.frombuffer(data, dtype=np.uint8).copy()
        for rule in rules:
            hit = self.rng.random(out.size) < rule.fault.rate
            if hit.any():
                self._acted(rule, t, "bytes_corrupted")
                self.counts["bytes_corrupted"] += int(hit.sum()) - 1
                out[hit] ^= self.rng.integers(1, 256, size=int(hit.sum()), dtype=np.uint8)  # never a no-op
        return out.tobytes()

    # --- node hooks --------------------------------------------------------------------------------
    def silent(self, t: float, node_id: int) -> bool:
        for rule in self._of.get("silent", ()):
            if rule.node == node_id and _active(rule.fault, t):
                if rule.first_t is None:
                    rule.first_t = t
                return True
        return False

    def encoder_counts(self, t: float, node_id: int, counts: int) -> int:
        for rule in self._of.get("encoder_jump", ()):
            if rule.node == node_id and _active(rule.fault, t):
                self._acted(rule, t, "encoder_jumped")
                counts += rule.fault.counts
        return counts

    def daq_counts(
        self, t: float, counts: np.ndarray, saturated: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        stuck = self._of.get("sensor_stuck", ())
        rails = self._of.get("sensor_saturated", ())
        if not stuck and not rails:
            return counts, saturated
        counts, saturated = np.array(counts), np.array(saturated)
        for rule in stuck:
            ch = rule.fault.channel - 1
            if _active(rule.fault, t):
                self._acted(rule, t, "stuck")
                value = rule.fault.value if rule.fault.value is not None else self._stuck_last.get(ch)
                if value is not None:
                    counts[ch] = value
            elif rule.first_t is None:
                self._stuck_last[ch] = int(counts[ch])
        for rule in rails:
            if _active(rule.fault, t):
                self._acted(rule, t, "saturated")
                ch = rule.fault.channel - 1
                counts[ch] = self._code_max if rule.fault.sign > 0 else self._code_min
                saturated[ch] = True
        return counts, saturated

    def drive_fault(self, t: float, node_id: int) -> int | None:
        for i, rule in enumerate(self._of.get("drive_fault", ())):
            if rule.node == node_id and i not in self._tripped and _active(rule.fault, t):
                self._tripped.add(i)
                self._acted(rule, t, "drive_fault")
                return CATALOGUE.enums["FaultCode"][rule.fault.code.upper()]
        return None

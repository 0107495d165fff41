"""What the bus shows, frame by frame: per-node rates, heartbeat states, missing and stale answers, load.

Fed from either end of the same data: the lines of a run's bus.log as they are flushed, or a listen-only
python-can bus (`rig monitor --bus`). Frames are decoded with the catalogue; a frame the catalogue does
not know is counted as unknown, never guessed at. Rates and load are over a sliding window of frame
timestamps, so they read the same for a trace replayed at any speed. A simulated run's bus.log carries
wall-clock stamps of a lockstep run that went many times faster than real time: with `period` set, a frame
is timed by the SYNCs before it (the run's own t, SYNC k at k periods) instead. A node's kind comes from
the config when given (`kinds`), else from the first message only one kind of node sends (ENC_STATE: a
joint, DAQ_A: the DAQ); until then it is "?" (a HEARTBEAT alone does not say).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

from firmware_protocol.busload import classic_bits
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import decode
from firmware_protocol.errors import ProtocolError

# Messages a node sends in answer to each SYNC, carrying that SYNC's counter.
_ANSWERS = frozenset({"ENC_STATE", "DAQ_A", "DAQ_B"})


@dataclass
class NodeStats:
    node: int
    kind: str  # JOINT, DAQ or HOST (the config's, or the catalogue's senders); "?" until known
    frames: deque[float] = field(default_factory=deque)  # timestamps within the window
    total: int = 0
    state: str | None = None  # last HEARTBEAT.state
    heartbeat_at: float | None = None
    missing: int = 0  # state frames (of those it sends) not received in a SYNC period, as the HAL counts
    stale: int = 0  # state frames carrying another SYNC's counter (the right one is then missing too)
    faults: list[str] = field(default_factory=list)
    answered: set[int] = field(default_factory=set)  # frame ids with this period's counter
    answers: set[int] = field(default_factory=set)  # frame ids it has ever answered a SYNC with

    def rate(self, now: float, window: float) -> float:
        _prune(self.frames, now - window)
        return len(self.frames) / window

    def heartbeat_age(self, now: float) -> float | None:
        return None if self.heartbeat_at is None else max(0.0, now - self.heartbeat_at)


class BusStats:
    def __init__(self, *, window_s: float = 1.0, bitrate: float | None = None,
                 kinds: Mapping[int, str] | None = None, period: float | None = None) -> None:
        self.window = window_s
        self.bitrate = bitrate
        self.kinds = dict(kinds or {})  # node id -> JOINT or DAQ, from the config
        self.period = period  # s a SYNC period: frames timed by the SYNC count (a lockstep run's t)
        self._sync_t = 0.0
        self.nodes: dict[int, NodeStats] = {}
        self.host = NodeStats(0, "HOST")
        self.frames = 0
        self.error_frames = 0
        self.unknown = 0
        self.undecodable = 0  # a known id whose payload the codec refused (length, value)
        self.syncs = 0
        self.now = 0.0
        self._bits: deque[tuple[float, int]] = deque()  # (timestamp, bits) within the window
        self._sync_counter: int | None = None
        self._routes: dict[int, tuple[str, NodeStats | None]] = {}

    def _node(self, node: int, kind: str) -> NodeStats:
        stats = self.nodes.get(node)
        if stats is None:
            stats = self.nodes[node] = NodeStats(node, kind)
        return stats

    def _route(self, frame_id: int) -> tuple[str, NodeStats | None]:
        """(message name, whose stats) of a frame id, looked up in the catalogue once per id."""
        try:
            spec, node = CATALOGUE.lookup(frame_id)
        except ProtocolError:
            return "", None
        if not spec.node_addressed or node == 0:
            return spec.name, self.host
        only = spec.senders[0] if len(spec.senders) == 1 and spec.senders[0] != "HOST" else None
        stats = self._node(node, self.kinds.get(node) or only or "?")
        if stats.kind == "?" and only:
            stats.kind = only
        return spec.name, stats

    def feed(self, t: float, frame_id: int, data: bytes, *, is_error: bool = False,
             is_rx: bool = True) -> None:
        """One frame seen on the bus at time t (s; with `period`, the SYNC count times instead)."""
        route = None if is_error else self._routes.get(frame_id)
        if route is None and not is_error:  # looked up once per id
            route = self._routes[frame_id] = self._route(frame_id)
        if self.period is not None:
            if route is not None and route[0] == "SYNC":
                self._sync_t = self.syncs * self.period
            t = self._sync_t
        if t > self.now:
            self.now = t
        self.frames += 1
        if route is None:  # an error frame
            self.error_frames += 1
            return
        self._bits.append((t, classic_bits(len(data))))
        while self._bits and self._bits[0][0] <= t - self.window:
            self._bits.popleft()
        name, stats = route
        if stats is None:
            self.unknown += 1
            return
        stats.frames.append(t)
        _prune(stats.frames, t - self.window)
        stats.total += 1
        try:
            msg = decode(frame_id, bytes(data))
        except ProtocolError:
            self.undecodable += 1
            return
        if name == "SYNC":
            self._close_sync_period()
            self.syncs += 1
            self._sync_counter = msg.counter
        elif name == "HEARTBEAT":
            stats.state = msg.state.name.lower()
            stats.heartbeat_at = t
        elif name == "FAULT":
            stats.faults.append(msg.fault_code.name.lower())
            stats.state = msg.node_state.name.lower()
        elif name in _ANSWERS:
            stats.answers.add(frame_id)
            if self._sync_counter is not None and msg.counter != self._sync_counter:
                stats.stale += 1
            else:
                stats.answered.add(frame_id)

    def _close_sync_period(self) -> None:
        if self._sync_counter is None:
            return
        for stats in self.nodes.values():
            stats.missing += len(stats.answers - stats.answered)
            stats.answered.clear()

    def load(self) -> float | None:
        """Fraction of the bitrate the last window's frames took (stuffing counted as worst case)."""
        if not self.bitrate:
            return None
        return sum(b for _, b in self._bits) / (self.bitrate * self.window)

    def rate(self) -> float:
        """Frames per second on the bus over the last window (error frames not counted)."""
        return len(self._bits) / self.window


def _prune(times: deque[float], before: float) -> None:
    while times and times[0] <= before:
        times.popleft()

"""The frames the simulated nodes send besides their SYNC sample: HEARTBEAT and FAULT, made one way for
SimRig (boot, NMT, idle heartbeats, the wall-clock watchdog) and the Python SYNC cycle (sim_backend.cycle);
a node a hook silences sends none. And the layout of the DAQ's sample frames, read from the catalogue."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE, DAQ_MESSAGES

from .errors import SimError
from .faults import Frame, NodeHooks
from .nodes.joint import FaultCode, NodeState

_M = codec.messages
DETAIL_MAX = CATALOGUE.spec("FAULT").signal("detail").raw_max  # a longer count saturates


class Node(Protocol):
    """What a heartbeat needs of a node (a Python node or a compiled one)."""

    node_id: int
    state: int

    def next_heartbeat_counter(self) -> int: ...


class Drive(Node, Protocol):
    fault_code: int


class NodeFrames:
    """HEARTBEAT and FAULT frames, muted for a node that `hooks` silences at time t."""

    def __init__(self, hooks: NodeHooks) -> None:
        self.hooks = hooks
        self.boot = 1  # HEARTBEAT.boot: the nodes' power-ups modulo 256 (SimRig.power_cycle counts them)

    def heartbeats(self, t: float, node: Node, states: Iterable[int]) -> list[Frame]:
        if self.hooks.silent(t, node.node_id):
            return []
        boot = self.boot
        beats = [_M.HEARTBEAT(node.node_id, NodeState(s), node.next_heartbeat_counter(), boot)
                 for s in states]
        return [codec.encode(b) for b in beats]

    def all_heartbeats(self, t: float, nodes: Iterable[Node]) -> list[Frame]:
        """Every node's heartbeat of its present state."""
        out: list[Frame] = []
        for node in nodes:
            out += self.heartbeats(t, node, [node.state])
        return out

    def fault(self, t: float, joint: Drive, detail: int) -> list[Frame]:
        """A drive entering fault: FAULT (its code, `detail` saturated) and its fault heartbeat."""
        if self.hooks.silent(t, joint.node_id):
            return []
        code = FaultCode(joint.fault_code)
        frame = codec.encode(_M.FAULT(joint.node_id, code, min(detail, DETAIL_MAX), NodeState.FAULT))
        return [frame, *self.heartbeats(t, joint, [NodeState.FAULT])]


def daq_frames() -> tuple[tuple[type, Callable, int, int], ...]:
    """(message, its encoder, lo, hi) per DAQ frame: it carries channels lo..hi-1, as the catalogue's
    ch_k/sat_k say.

    The frames are built positionally (keywords cost more a frame), so their field order is checked here.
    """
    channels = CATALOGUE.numbered(DAQ_MESSAGES, "ch")
    flags = CATALOGUE.numbered(DAQ_MESSAGES, "sat")
    out, lo = [], 0
    for name, ch, sat in zip(DAQ_MESSAGES, channels, flags, strict=True):
        fields = CATALOGUE.spec(name).field_names
        if fields != ("node", *ch, *sat, "counter"):
            raise SimError(f"{name}: fields {fields} are not node, its channels, their flags, counter")
        cls = getattr(_M, name)
        out.append((cls, codec.encoder(cls), lo, lo + len(ch)))
        lo += len(ch)
    return tuple(out)

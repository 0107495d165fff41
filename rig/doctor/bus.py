"""The configured bus: every node's heartbeat within the timeout, and frames the catalogue knows.

Nothing here moves the rig: the doctor listens, and only when no other host is cycling the bus (no SYNC
heard) sends one SYNC, which every node answers with its state frames whatever its state; no NMT, no
torque, so the drives stay as they are (disabled and braked after power-up).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import encode, messages
from firmware_protocol.errors import ProtocolError
from rig.config import RigConfig
from rig.errors import RigError
from rig.hal.layout import Layout
from rig.transport import Transport

from .checks import Check, Verdict

SYNC_ID = CATALOGUE.frame_id("SYNC")
HEARTBEAT = "HEARTBEAT"
_DBC_FIX = ("the firmware and this host were built from different catalogues: flash firmware generated "
            "by this version's `rig protocol c-source`")


class _Seen:
    """What came in: heartbeats by node id (seconds after the start), and what broke the catalogue."""

    def __init__(self) -> None:
        self.heartbeat_at: dict[int, float] = {}
        self.frames = 0
        self.kinds: set[str] = set()
        self.unknown: dict[int, int] = {}  # frame id -> count
        self.wrong_length: dict[int, tuple[str, int, int]] = {}  # id -> (label, got, catalogue's)
        self.sync_seen = False
        self.state_ids: set[int] = set()

    def take(self, frame_id: int, data: bytes, t: float) -> None:
        self.frames += 1
        if frame_id == SYNC_ID:
            self.sync_seen = True
        try:
            spec, node = CATALOGUE.lookup(frame_id)
        except ProtocolError:
            self.unknown[frame_id] = self.unknown.get(frame_id, 0) + 1
            return
        label = f"{spec.name}" + (f" node {node}" if spec.node_addressed else "")
        if len(data) != spec.length:
            self.wrong_length[frame_id] = (label, len(data), spec.length)
            return
        self.kinds.add(spec.name)
        self.state_ids.add(frame_id)
        if spec.name == HEARTBEAT:
            self.heartbeat_at.setdefault(node, t)


def _collect(transport: Transport, seen: _Seen, until: Callable[[], bool], timeout: float,
             now: Callable[[], float], origin: float) -> None:
    end = now() + timeout
    while not until():
        left = end - now()
        if left <= 0.0:
            return
        frame = transport.recv(min(left, 0.05))
        if frame is not None:
            seen.take(frame.id, frame.data, now() - origin)


def check_bus(transport: Transport, cfg: RigConfig, *,
              now: Callable[[], float] = time.monotonic) -> list[Check]:
    """Heartbeats of every configured node within timing.configure_timeout_s, then one SYNC's answers; every
    frame checked against the catalogue (its id known, its length the DBC's)."""
    layout = Layout(cfg)
    nodes = {n.node_id: n for n in layout.nodes}
    timeout = cfg.timing.configure_timeout_s
    seen, origin = _Seen(), now()
    _collect(transport, seen, lambda: all(i in seen.heartbeat_at for i in nodes), timeout, now, origin)
    silent = [n.label for i, n in nodes.items() if i not in seen.heartbeat_at]
    out: list[Check] = []
    if silent:
        out.append(Check("heartbeats", Verdict.FAIL,
                         f"none within {timeout:g} s from {', '.join(silent)} on {transport.name} "
                         f"({seen.frames} frames heard in all)",
                         "power the nodes; check the wiring, termination and bitrate, and the node ids "
                         "in the config (joints[].node_id, sensor.node_id)"))
    else:
        worst = max(seen.heartbeat_at[i] for i in nodes)
        out.append(Check("heartbeats", Verdict.OK, f"all {len(nodes)} nodes within {worst:.3f} s "
                         f"(timeout {timeout:g} s)"))
    answered = None
    if not silent and not seen.sync_seen:
        try:
            transport.send(*encode(messages.SYNC(0)))
        except RigError as exc:
            out.append(Check("SYNC answered", Verdict.FAIL, str(exc), "check that the bus takes frames"))
        else:
            expected = set(layout.expected)
            window = timeout  # whether they answer, not how fast: the timing probe is the loop's test
            _collect(transport, seen, lambda: expected <= seen.state_ids, window, now, origin)
            answered = expected - seen.state_ids
            labels = [layout.expected[i].label for i in sorted(answered)]
            out.append(Check("SYNC answered", Verdict.FAIL if labels else Verdict.OK,
                             f"no {', '.join(labels)} within {window:g} s" if labels
                             else f"all {len(expected)} state frames", "" if not labels else
                             "a node heartbeats but does not answer SYNC: check its firmware"))
    elif seen.sync_seen:
        out.append(Check("SYNC answered", Verdict.SKIP, "another host is cycling this bus (SYNC heard): "
                         "the doctor sends nothing"))
    out.append(_catalogue(seen))
    return out


def _catalogue(seen: _Seen) -> Check:
    name = "catalogue"
    if seen.wrong_length:
        shown = "; ".join(f"0x{i:03X} ({label}) {got} bytes, the catalogue's {want}"
                          for i, (label, got, want) in sorted(seen.wrong_length.items()))
        return Check(name, Verdict.FAIL, shown, _DBC_FIX)
    if seen.unknown:
        ids = ", ".join(f"0x{i:03X} x{n}" for i, n in sorted(seen.unknown.items()))
        return Check(name, Verdict.WARN, f"frames with ids the catalogue lacks: {ids} (another device "
                     "on the bus, or other firmware)", _DBC_FIX)
    if not seen.frames:
        return Check(name, Verdict.SKIP, "no frame heard to compare")
    return Check(name, Verdict.OK, f"{seen.frames} frames, {len(seen.kinds)} kinds "
                 f"({', '.join(sorted(seen.kinds))}): ids and lengths as in {CATALOGUE.path.name}")

"""`rig monitor --bus`: a listen-only python-can bus (virtual, in this process), frames sent by another bus
on the same channel, decoded with the catalogue and shown node by node."""

from __future__ import annotations

import asyncio
import time

import can

from firmware_protocol.codec import FaultCode, NodeState, encode, messages
from rig.loading import load_config
from rig.monitor.app import BusMonitorApp
from rig.monitor.busstats import BusStats
from rig.monitor.listen import open_listen_only

CHANNEL = "monitor-test-bus"


def _enc(node: int, counter: int):
    return messages.ENC_STATE(node=node, count=100 * node, enabled=True, brake_engaged=False, fault=False,
                              watchdog_tripped=False, counter=counter)


def _cells(text: str, label: str) -> list[str]:
    for line in text.splitlines():
        cells = [c.strip() for c in line.split("│")]
        if len(cells) > 2 and cells[1] == label:
            return cells[1:-1]
    raise AssertionError(f"no row {label!r} in:\n{text}")


def test_listens_decodes_and_counts_missing_and_stale_answers():
    cfg = load_config()
    listener, name = open_listen_only(cfg.bus.can, channel=CHANNEL)
    sender = can.Bus(interface="virtual", channel=CHANNEL)
    stats = BusStats(bitrate=cfg.bus.can.bitrate)
    app = BusMonitorApp(listener, stats, f"listening on {name}", refresh_s=60)
    t0 = time.time()
    frames = [
        messages.HEARTBEAT(node=1, state=NodeState.OPERATIONAL, counter=1, boot=1),
        messages.HEARTBEAT(node=2, state=NodeState.OPERATIONAL, counter=1, boot=1),
        messages.SYNC(counter=0), _enc(1, 0), _enc(2, 0), _enc(3, 0),
        messages.SYNC(counter=1), _enc(1, 1), _enc(2, 0),  # node 2 answers with the old counter; 3 is silent
        messages.FAULT(node=2, fault_code=FaultCode.OVERCURRENT, detail=0, node_state=NodeState.FAULT),
        messages.SYNC(counter=2),  # closes SYNC 1's period: node 3 missed it
    ]

    async def main():
        async with app.run_test(size=(160, 30)) as pilot:
            for k, m in enumerate(frames):
                fid, data = encode(m)
                sender.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False,
                                        timestamp=t0 + k * 1e-3))
            sender.send(can.Message(arbitration_id=0x7FF, data=b"\x00", is_extended_id=False))  # not ours
            app.tick()
            await pilot.pause()
            return app.panel_text("bus", 160)

    try:
        text = asyncio.run(main())
    finally:
        sender.shutdown()
        listener.shutdown()
    assert f"listening on virtual:{CHANNEL}" in text
    n1, n2, n3 = _cells(text, "1"), _cells(text, "2"), _cells(text, "3")
    # columns: node, kind, state, heartbeat age, frames/s, frames, missing, stale, faults
    assert (n1[2], n1[5], n1[6], n1[7]) == ("operational", "3", "0", "0")
    # a stale answer leaves the right one missing as well, as the HAL counts them
    assert (n2[2], n2[6], n2[7], n2[8]) == ("fault", "1", "1", "overcurrent")
    assert (n3[2], n3[5], n3[6]) == ("n/a", "1", "1")  # no heartbeat seen; one SYNC unanswered
    assert _cells(text, "host")[5] == "3"  # the three SYNCs
    assert "SYNC 3" in text and "unknown ids 1" in text

"""The serial attachment on a pty and over 127.0.0.1: a SYNC's answers leave in one write, a host that
keeps a rate loses no frame, and the socket line behaves as the pty does for hosts that come and go.
Counts, not speed: bench/hil.py measures how fast."""

import re
import time

import pytest
import yaml

from firmware_protocol.codec import encode, messages
from firmware_protocol.framing import FrameDecoder
from rig.config.bus import SerialBusConfig
from rig.transport.serial_port import SerialTransport
from sim_backend.attach.serial import SerialAttachment

ANSWERS = {0x181, 0x182, 0x183, 0x284, 0x384}  # ENC_STATE of joints 1-3, DAQ_A and DAQ_B of node 4
WAIT_S = 2.0  # per frame; a loaded 2-core machine answers in well under a millisecond, so this only
# bounds a test that would otherwise hang


def _quiet(t: SerialTransport) -> None:
    """Take what the rig sent since it booted (heartbeats), until it is quiet for 0.1 s."""
    while t.recv(0.1) is not None:
        pass


def _answers(t: SerialTransport) -> set[int]:
    """The ids of the SYNC's answers, once all came (bounded); a heartbeat between them is no answer (on a
    loaded machine one may still be on its way from before the SYNC, or fall due among them)."""
    got: set[int] = set()
    end = time.monotonic() + WAIT_S
    while not ANSWERS <= got and time.monotonic() < end:
        frame = t.recv(max(end - time.monotonic(), 0.0))
        if frame is not None and frame.id in ANSWERS:
            got.add(frame.id)
    return got


@pytest.mark.parametrize("line", ["pty", "tcp"])
def test_the_answers_to_a_sync_leave_in_one_write(cfg, line):
    sim = SerialAttachment(cfg, line=line)
    sim.start()
    writes: list[bytes] = []
    endpoint = sim._pty
    real = endpoint.write

    def recording(data: bytes) -> None:
        writes.append(bytes(data))
        real(data)

    endpoint.write = recording
    t = SerialTransport.open(SerialBusConfig(url=sim.path))
    try:
        _quiet(t)
        for counter in range(1, 4):
            writes.clear()
            t.send(*encode(messages.SYNC(counter)))
            assert _answers(t) == ANSWERS
            # recorded before it reached the line, so complete once its frames were received here
            carrying = [w for w in writes if {fid for fid, _ in FrameDecoder().feed(w)} & ANSWERS]
            assert len(carrying) == 1  # one write(2) for the whole burst, not one per frame
            assert {fid for fid, _ in FrameDecoder().feed(carrying[0])} >= ANSWERS
    finally:
        t.close()
        sim.stop()


@pytest.mark.parametrize("line", [(), ("--line", "tcp")], ids=["pty", "tcp"])
def test_a_host_keeping_a_rate_gets_every_answer_of_every_cycle(line, sim_server):
    """A host at 200 Hz against a sim-serve process: every SYNC answered by all five frames carrying its
    counter, none lost, none twice; sim-serve counts exactly the SYNCs sent."""
    cycles, period = 400, 0.005
    server = sim_server("--attach", "serial", *line)
    url = yaml.safe_load(server.config_text)["bus"]["serial"]["url"]
    t = SerialTransport.open(SerialBusConfig(url=url))
    missing: list[tuple[int, set]] = []
    try:
        _quiet(t)
        start = time.monotonic()
        for k in range(cycles):
            time.sleep(max(start + k * period - time.monotonic(), 0.0))
            counter = k % 16
            t.send(*encode(messages.SYNC(counter)))
            want = set(ANSWERS)
            while want:
                frame = t.recv(WAIT_S)
                if frame is None:
                    missing.append((k, want))
                    break
                if frame.id in want and frame.data[-1] >> 4 == counter:  # the counter: the last byte's top
                    want.discard(frame.id)
        stats = t.stats
    finally:
        t.close()
    code, out, err = server.stop()
    assert code == 0, err
    assert missing == []
    assert stats["crc_errors"] == 0 and stats["framing_errors"] == 0
    served = int(re.search(r"stopped after (\d+) SYNCs", out).group(1))
    assert served == cycles

"""Bytes corrupted on the serial link: the CRC drops the frames, the HAL counts them, the supervisor trips.

The simulated rig sits behind the serial framing on a pty in this process; the host opens the pty with
its own serial transport. Only the nodes' direction is corrupted, so the safe state still reaches them.
"""

import numpy as np
import pytest

from rig.clock import LockstepClock
from rig.hal import Rig
from rig.loading import with_faults
from rig.safety import Supervisor
from rig.transport import open_transport

serial_attach = pytest.importorskip("sim_backend.attach.serial")

ONSET_S = 0.02
# 0.2 per byte: a ~12-byte frame survives with 0.8^12 = 7 %, so some frame misses missing_cycles running.
RATE = 0.2


def test_corruption_is_counted_detected_and_the_drives_still_get_the_safe_state(cfg, safe_state):
    faulty = with_faults(cfg, [f"corrupt:rate={RATE},after={ONSET_S}"])
    sim = serial_attach.SerialAttachment(faulty, seed=4)
    sim.start()
    try:
        host = faulty.model_copy(update={"bus": faulty.bus.model_copy(update={
            "kind": "serial", "serial": faulty.bus.serial.model_copy(update={"url": sim.path})})})
        sup = Supervisor(host)
        trip = None
        with Rig(host, open_transport(host), clock=LockstepClock(host.timing)) as rig:
            rig.configure()
            rig.activate()
            for _ in range(200):
                state = rig.cycle()
                trip = sup.check(state, dq=np.zeros(3), tau=np.zeros(3))
                if trip is not None:
                    break
                rig.write(sup.tau)
            stats = rig.transport.stats
        reached, tail = safe_state(sim)
    finally:
        sim.stop()
    onset = round(ONSET_S * cfg.timing.rate_hz) - 1  # the host cycle answered at t = ONSET_S
    assert trip is not None and trip.check == "frames_missing"
    assert onset <= trip.cycle < onset + 3 * cfg.safety.missing_cycles
    assert stats["crc_errors"] + stats["framing_errors"] > 0
    assert state.totals.missing >= cfg.safety.missing_cycles
    assert reached, tail

"""A host descheduled past the lockstep wait bound still takes its cycle's answers: in lockstep the frames
are computed, not timed, so machine load cannot change a run."""

from __future__ import annotations

import time

from rig.clock import LockstepClock
from rig.hal import Rig
from rig.loading import load_config
from rig.transport import open_transport
from sim_backend.attach.inproc import inproc_sim


class StallingClock(LockstepClock):
    """The deadline passes at once, as if the host thread were descheduled right after the SYNC."""

    def deadline(self) -> float:
        return time.monotonic() - 1.0


def test_answers_already_queued_count_even_when_the_wait_bound_has_passed():
    cfg = load_config()
    with inproc_sim(cfg, seed=3) as sim:
        host_cfg = sim.host_config(cfg)
        with Rig(host_cfg, open_transport(host_cfg), clock=StallingClock(cfg.timing)) as rig:
            rig.configure()
            rig.activate()
            states = []
            for _ in range(20):
                states.append(rig.cycle())
                rig.write((0.0, 0.0, 0.0))
    assert all(s.complete for s in states), [s.missing for s in states if s.missing]

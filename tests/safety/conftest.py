"""A healthy RigState of the default config, with any field overridden: the supervisor's input, no bus."""

from __future__ import annotations

import numpy as np
import pytest

from rig.hal.state import FrameCounts, NodeStatus, RigState
from rig.loading import load_config


@pytest.fixture(scope="session")
def cfg():
    return load_config()


@pytest.fixture(scope="session")
def make_state(cfg):
    n = cfg.n_joints
    period = cfg.timing.period
    names = [(j.name, j.node_id) for j in cfg.joints] + [("daq", cfg.sensor.node_id)]

    def make(cycle: int = 0, nodes: dict | None = None, **fields) -> RigState:
        statuses = []
        for name, node_id in names:
            status = NodeStatus(name=name, node_id=node_id, state=2, enabled=True, brake=False, fault=False,
                                watchdog=False, heartbeat_age=0.01, last_fault=None)
            if nodes and name in nodes:
                status = status._replace(**nodes[name])
            statuses.append(status)
        base = dict(
            cycle=cycle, t=cycle * period, counter=cycle % 16, q=np.full(n, 0.1), counts=np.zeros(n),
            daq_counts=(np.arange(6) * 100 + cycle % 7).astype(np.int64),  # a live ADC: noise moves it
            forces=np.zeros(6), wrench=np.zeros(6),
            wrench_valid=True, saturated=np.zeros(6, dtype=bool), nodes=tuple(statuses), missing=(),
            stale=(), faults=(), totals=FrameCounts(), overruns=0,
        )
        base.update(fields)
        return RigState(**base)

    return make

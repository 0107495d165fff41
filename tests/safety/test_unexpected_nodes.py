"""Frames from node ids the config does not have are counted by the HAL and never acted on by safety.

A rogue node on the simulated rig's own virtual bus claims to be node 9 (ENC_STATE, an asserted ESTOP,
a FAULT, a heartbeat in fault) between cycles; the run sees every configured frame, counts the rogue
ones as unknown, and the supervisor does not trip.
"""

import uuid

import can
import numpy as np
import pytest

from firmware_protocol.codec import FaultCode, NodeState, encode, messages
from rig.clock import LockstepClock
from rig.hal import Rig
from rig.loading import load_config
from rig.safety import Supervisor
from rig.transport import CanTransport

virtual = pytest.importorskip("sim_backend.attach.virtual")
M = messages
ROGUE = 9  # not a configured node (joints 1-3, DAQ 4)
ROGUE_FRAMES = [
    M.ENC_STATE(ROGUE, 123456, True, False, False, False, 0),
    M.ESTOP(node=ROGUE, asserted=True, source=1),
    M.FAULT(ROGUE, FaultCode.OVERCURRENT, 7, NodeState.FAULT),
    M.HEARTBEAT(ROGUE, NodeState.FAULT, 0, 1),
]


def test_a_rogue_node_is_counted_and_ignored():
    cfg = load_config()
    can_cfg = cfg.bus.can.model_copy(update={"channel": f"rogue-{uuid.uuid4().hex}"})
    cfg = cfg.model_copy(update={"bus": cfg.bus.model_copy(update={"can": can_cfg})})
    sup = Supervisor(cfg)
    cycles = 50
    with virtual.virtual_sim(cfg, seed=2), \
            can.Bus(interface="virtual", channel=can_cfg.channel) as rogue, \
            Rig(cfg, CanTransport.open(can_cfg), clock=LockstepClock(cfg.timing)) as rig:
        rig.configure()
        rig.activate()
        for k in range(cycles):
            for msg in ROGUE_FRAMES:
                fid, data = encode(msg)
                rogue.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
            state = rig.cycle()
            assert sup.check(state, dq=np.zeros(3), tau=np.zeros(3)) is None, k
            assert state.complete and not state.faults and not state.estops
            assert all(n.node_id != ROGUE for n in state.nodes)
            rig.write(sup.tau)
        # Every rogue frame was counted (the last cycle's may still be queued behind its SYNC answer).
        assert state.totals.unknown >= len(ROGUE_FRAMES) * (cycles - 1)
        assert state.totals.faults == 0

"""A tiny fake rig for the HAL tests: one thread on a python-can virtual bus answering SYNC with fixed
frames, following NMT the way the contract says, and recording every frame the host sent.

It is deliberately not the simulator (sim_backend): the lifecycle is tested against frames the test
chooses, so a failure points at the HAL.
"""

from __future__ import annotations

import threading
import time
import uuid

import can
import pytest

from firmware_protocol.codec import FaultCode, NmtCommand, NodeState, decode, encode, messages
from rig.clock import LockstepClock
from rig.hal import Rig
from rig.loading import load_config
from rig.transport import CanTransport

POLL = 0.005  # s, the fake's receive timeout: bounds how long stop() waits for its thread


def make_cfg(**timing):
    cfg = load_config()
    timing.setdefault("configure_timeout_s", 1.0)
    timing.setdefault("lockstep_timeout_s", 0.5)
    bus = cfg.bus.model_copy(
        update={"can": cfg.bus.can.model_copy(update={"channel": f"hal-{uuid.uuid4().hex}"})}
    )
    return cfg.model_copy(update={"bus": bus, "timing": cfg.timing.model_copy(update=timing)})


class FakeRig:
    def __init__(self, cfg, *, silent=()):
        self.cfg = cfg
        self.joint_ids = [j.node_id for j in cfg.joints]
        self.daq_id = cfg.sensor.node_id
        self.silent = set(silent)  # node ids that never send anything
        self.state = {n: NodeState.READY for n in [*self.joint_ids, self.daq_id]}
        self.brake = dict.fromkeys(self.joint_ids, True)
        self.counts = [0] * len(self.joint_ids)  # the signed 24-bit field each ENC_STATE carries
        self.daq = [0] * 6
        self.daq_flags = [False] * 6
        self.drop: set[str] = set()  # "ENC_STATE:<node>", "DAQ_A", "DAQ_B": not sent
        self.counter_offset: dict[str, int] = {}  # same keys: answer with counter + offset (stale)
        self.extra: list[tuple[int, bytes]] = []  # raw frames sent before the answers of every SYNC
        self.received: list = []  # decoded frames from the host, in order
        self.syncs = 0
        self.error: BaseException | None = None
        self._bus = can.Bus(interface="virtual", channel=cfg.bus.can.channel)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self):
        for n in self.state:
            self._heartbeat(n)
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._bus.shutdown()
        if self.error is not None:
            raise self.error

    def host_frames(self, name):
        return [m for m in self.received if type(m).__name__ == name]

    # ---- node behaviour ----
    def _send(self, frame_id, data):
        self._bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    def _send_msg(self, msg):
        node = getattr(msg, "node", None)
        if node not in self.silent:
            self._send(*encode(msg))

    def _heartbeat(self, node):
        self._send_msg(messages.HEARTBEAT(node=node, state=self.state[node], counter=0, boot=1))

    def fault(self, node, code=FaultCode.WATCHDOG, detail=7):
        self.state[node] = NodeState.FAULT
        self._send_msg(messages.FAULT(node=node, fault_code=code, detail=detail, node_state=NodeState.FAULT))

    def _run(self):
        period = self.cfg.timing.heartbeat_period_s
        last = time.monotonic()
        try:
            while not self._stop.is_set():
                m = self._bus.recv(POLL)
                if m is not None and not (m.is_error_frame or m.is_extended_id):
                    self._handle(decode(m.arbitration_id, bytes(m.data)))
                if self.syncs == 0 and time.monotonic() - last > period:  # a late host still sees us
                    last = time.monotonic()
                    for n in self.state:
                        self._heartbeat(n)
        except BaseException as exc:  # surfaced by stop(), never lost
            self.error = exc

    def _handle(self, msg):
        self.received.append(msg)
        name = type(msg).__name__
        if name == "NMT":
            for n in self.state if msg.target_node == 0 else [msg.target_node]:
                self._nmt(n, msg.command)
        elif name == "SYNC":
            self.syncs += 1
            for fid, data in self.extra:
                self._send(fid, data)
            self._answer(msg.counter)

    def _nmt(self, n, cmd):
        before = self.state[n]
        if cmd == NmtCommand.ENABLE and before != NodeState.FAULT:
            self.state[n] = NodeState.OPERATIONAL
        elif cmd == NmtCommand.DISABLE and before == NodeState.OPERATIONAL:
            self.state[n] = NodeState.READY
        elif cmd in (NmtCommand.CLEAR_FAULT, NmtCommand.RESET) and before == NodeState.FAULT:
            self.state[n] = NodeState.READY
        elif cmd in (NmtCommand.BRAKE_ON, NmtCommand.BRAKE_OFF) and n in self.brake:
            self.brake[n] = cmd == NmtCommand.BRAKE_ON
        if self.state[n] != before:
            self._heartbeat(n)

    def _counter(self, key, counter):
        return (counter + self.counter_offset.get(key, 0)) % 16

    def _answer(self, counter):
        for i, n in enumerate(self.joint_ids):
            key = f"ENC_STATE:{n}"
            if key in self.drop:
                continue
            on = self.state[n] == NodeState.OPERATIONAL
            self._send_msg(
                messages.ENC_STATE(
                    node=n,
                    count=self.counts[i],
                    enabled=on,
                    brake_engaged=self.brake[n],
                    fault=self.state[n] == NodeState.FAULT,
                    watchdog_tripped=False,
                    counter=self._counter(key, counter),
                )
            )
        c, f = self.daq, self.daq_flags
        if "DAQ_A" not in self.drop:
            self._send_msg(
                messages.DAQ_A(
                    node=self.daq_id,
                    ch_1=c[0],
                    ch_2=c[1],
                    ch_3=c[2],
                    sat_1=f[0],
                    sat_2=f[1],
                    sat_3=f[2],
                    counter=self._counter("DAQ_A", counter),
                )
            )
        if "DAQ_B" not in self.drop:
            self._send_msg(
                messages.DAQ_B(
                    node=self.daq_id,
                    ch_4=c[3],
                    ch_5=c[4],
                    ch_6=c[5],
                    sat_4=f[3],
                    sat_5=f[4],
                    sat_6=f[5],
                    counter=self._counter("DAQ_B", counter),
                )
            )


@pytest.fixture
def fake():
    """fake(cfg=None, silent=()) -> (cfg, a started FakeRig); each is stopped and checked at teardown."""
    made = []

    def start(cfg=None, **kw):
        cfg = cfg or make_cfg()
        made.append(FakeRig(cfg, **kw).start())
        return cfg, made[-1]

    yield start
    for f in made:
        f.stop()


@pytest.fixture
def rig(fake):
    """An active Rig (lockstep clock) on a fake; closed at teardown."""
    cfg, node = fake()
    r = Rig(cfg, CanTransport.open(cfg.bus.can), clock=LockstepClock(cfg.timing))
    r.configure()
    r.activate()
    yield r, node
    r.close()

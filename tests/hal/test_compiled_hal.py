"""The compiled HAL data path (rig._chal) against the Python reference: the same frames in, the same
RigStates out, field by field, arrays bit for bit.

Both Rigs read the same frame sequence from an in-memory transport (a real Transport: SYNC k queues the
frames of cycle k, NMT queues the nodes' heartbeats) under the lockstep clock. The sequences are a whole
simulated Section 7 run's bus.log, read back by python-can's own LogReader, and seeded adversarial ones:
frames missing, stale, duplicated (alike and not), of the wrong length, of random bytes, out of order,
saturated channels and set flags, encoder counts across the 24-bit wrap and exactly half a turn of the
count apart, FAULT / ESTOP / HEARTBEAT frames (good ones and random bytes) and unknown ids between them.
The C does the reference's integer and IEEE double operations in the reference's order (-ffp-contract=off),
so no tolerance is needed: equality is required.
"""

from __future__ import annotations

import dataclasses
import random
from collections import deque
from pathlib import Path

import can
import numpy as np
import pytest

from firmware_protocol import cores
from firmware_protocol.catalogue import CATALOGUE, load_catalogue
from firmware_protocol.codec import EstopSource, FaultCode, NodeState, encode, messages
from rig.clock import LockstepClock
from rig.errors import RigError
from rig.experiment.runner import run_experiment
from rig.hal import Rig, RigState
from rig.hal import compiled as hal_core
from rig.hal.layout import Layout
from rig.loading import load_config
from rig.runlog import RunFolder, read_samples
from rig.transport import Frame, Transport

BUILT = cores.built("hal")
needs_core = pytest.mark.skipif(not BUILT, reason=f"rig._chal not built: {cores.automatic('hal')}")
SYNC, NMT = CATALOGUE.frame_id("SYNC"), CATALOGUE.frame_id("NMT")
WIRE = 1 << CATALOGUE.spec("ENC_STATE").signal("count").length  # the count's range on the wire


class Replay(Transport):
    """In memory: the nodes' heartbeats (operational after any NMT), and cycle k's frames on SYNC k."""

    name = "replay"

    def __init__(self, cfg, cycles: list[list[tuple[int, bytes]]]) -> None:
        super().__init__()
        self._cycles, self._k = cycles, 0
        self._queue: deque[tuple[int, bytes]] = deque()
        self._nodes = [j.node_id for j in cfg.joints] + [cfg.sensor.node_id]
        self._beat(NodeState.READY)

    def _beat(self, state: NodeState) -> None:
        self._queue.extend(encode(messages.HEARTBEAT(n, state, 0, 1)) for n in self._nodes)

    def send(self, frame_id: int, data: bytes) -> None:
        self._count("sent")
        if frame_id == SYNC:
            self._queue.extend(self._cycles[self._k] if self._k < len(self._cycles) else ())
            self._k += 1
        elif frame_id == NMT:
            self._beat(NodeState.OPERATIONAL)

    def recv(self, timeout: float) -> Frame | None:
        if not self._queue:
            return None
        self._count("received")
        return Frame(*self._queue.popleft(), 0.0)

    def _close(self) -> None:
        pass


def states(cfg, cycles, core: str) -> list[RigState]:
    with Rig(cfg, Replay(cfg, cycles), clock=LockstepClock(cfg.timing), core=core) as rig:
        assert rig.core == "compiled" if core == "compiled" else rig.core.startswith("python")
        rig.configure()
        rig.activate()
        return [rig.cycle() for _ in cycles]


def assert_same(a: RigState, b: RigState, k: int) -> None:
    for f in dataclasses.fields(RigState):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert type(x) is type(y) and x.dtype == y.dtype and x.shape == y.shape, (k, f.name, x, y)
            assert not x.flags.writeable and not y.flags.writeable, (k, f.name)
            assert x.tobytes() == y.tobytes(), (k, f.name, x, y)
        else:
            assert type(x) is type(y) and x == y, (k, f.name, x, y)


def assert_same_run(cfg, cycles) -> list[RigState]:
    c, p = states(cfg, cycles, "compiled"), states(cfg, cycles, "python")
    assert len(c) == len(p) == len(cycles)
    for k, (a, b) in enumerate(zip(c, p, strict=True)):
        assert_same(a, b, k)
    return p


# --- a whole simulated Section 7 run ------------------------------------------------------------------
def recorded_cycles(trace: Path) -> list[list[tuple[int, bytes]]]:
    """What the host received after each SYNC it sent, up to the next: cycle k's frames, in order."""
    cycles: list[list[tuple[int, bytes]]] = []
    for m in can.LogReader(str(trace)):
        if not m.is_rx and m.arbitration_id == SYNC:
            cycles.append([])
        elif m.is_rx and cycles:
            cycles[-1].append((m.arbitration_id, bytes(m.data)))
    return cycles


@pytest.fixture(scope="module")
def section7(tmp_path_factory):
    cfg = load_config()
    result = run_experiment(cfg, controller="fs1", out=tmp_path_factory.mktemp("run"))
    assert result.stop.ok, result.stop
    return cfg, recorded_cycles(result.folder / RunFolder.TRACE)


@needs_core
def test_a_recorded_section7_run_gives_the_same_states(section7):
    cfg, cycles = section7
    assert len(cycles) == 4001
    got = assert_same_run(cfg, cycles)
    assert all(s.complete for s in got) and sum(s.wrench_valid for s in got) == 4001
    moved = np.ptp([s.q for s in got], axis=0)
    assert moved.min() > 0.05 and np.abs([s.lam for s in got]).max() > 1.0  # a moving arm on the rule


@needs_core
def test_the_recorded_run_with_frames_lost_late_and_doubled(section7):
    """The same recording, every 7th cycle losing a frame, every 11th a frame of the cycle before (stale),
    every 13th a frame twice, every 17th the cycle's frames in reverse."""
    cfg, cycles = section7
    rng = random.Random(7)
    out = []
    for k, frames in enumerate(cycles):
        frames = list(frames)
        if k % 7 == 3:
            del frames[rng.randrange(len(frames))]
        if k % 11 == 5 and k > 0:
            frames.insert(rng.randrange(len(frames) + 1), rng.choice(cycles[k - 1]))
        if k % 13 == 8:
            frames.insert(rng.randrange(len(frames) + 1), rng.choice(frames))
        if k % 17 == 2:
            frames.reverse()
        out.append(frames)
    got = assert_same_run(cfg, out)
    assert sum(bool(s.missing) for s in got) > 400 and got[-1].totals.stale > 300
    assert got[-1].totals.duplicate > 150  # fewer than 4001 / 13: a doubled heartbeat is no duplicate


# --- adversarial sequences ----------------------------------------------------------------------------
def wire_count(c: int) -> int:
    return (c + WIRE // 2) % WIRE - WIRE // 2


def adversarial(cfg, n: int, seed: int) -> list[list[tuple[int, bytes]]]:
    rng = random.Random(seed)
    joints, daq = [j.node_id for j in cfg.joints], cfg.sensor.node_id
    nodes = [*joints, daq]
    half = WIRE // 2
    counts = [half - 40, -half + 25, 0]  # joint 1 counts up across the wrap, joint 2 down across it
    step = [7, -5, 0]
    codes = [0] * 6
    out = []
    for k in range(n):
        counter = k % 16
        counts[0] += step[0]
        counts[1] += step[1]
        r = rng.random()  # joint 3: a random walk, now and then a jump of exactly or almost half the range
        counts[2] += rng.choice([half, -half, half - 1, 1 - half]) if r < 0.05 else rng.randint(-300, 300)
        for i in range(6):
            r = rng.random()
            codes[i] = (-32768 if r < 0.03 else 32767 if r < 0.06 else -2048 if r < 0.08
                        else rng.randint(-32768, 32767))
        flags = [rng.random() < 0.04 for _ in range(6)]

        def enc(i, c, ctr, bits=(True, False, False, False)):
            return encode(messages.ENC_STATE(node=joints[i], count=wire_count(c), enabled=bits[0],
                                             brake_engaged=bits[1], fault=bits[2], watchdog_tripped=bits[3],
                                             counter=ctr))

        def daq_frames(ctr, c=codes, f=flags):
            return [encode(messages.DAQ_A(node=daq, ch_1=c[0], ch_2=c[1], ch_3=c[2], sat_1=f[0], sat_2=f[1],
                                          sat_3=f[2], counter=ctr)),
                    encode(messages.DAQ_B(node=daq, ch_4=c[3], ch_5=c[4], ch_6=c[5], sat_4=f[3], sat_5=f[4],
                                          sat_6=f[5], counter=ctr))]

        status = tuple(rng.random() < 0.6 if b == 0 else rng.random() < 0.2 for b in range(4))
        frames = [enc(i, counts[i], counter, status if rng.random() < 0.3 else (True, False, False, False))
                  for i in range(len(joints))] + daq_frames(counter)
        extra = []
        for fid, data in list(frames):
            r = rng.random()
            if r < 0.05:
                frames.remove((fid, data))  # missing
            elif r < 0.08:
                extra.append((fid, data))  # the same frame twice
            elif r < 0.10:
                extra.append((fid, data[:-1] if rng.random() < 0.5 else data + b"\0"))  # wrong length
            elif r < 0.12:
                frames.remove((fid, data))
                frames.append((fid, bytes(rng.getrandbits(8) for _ in data)))  # random bytes, any counter
            elif r < 0.13:
                frames.remove((fid, data))
                frames.append((fid, data[:2]))  # the only one of its kind is too short: bad and missing
        if rng.random() < 0.1:  # stale: another cycle's counter, before or after the fresh ones
            i = rng.randrange(len(joints))
            extra.append(enc(i, counts[i] + 1000, (counter + rng.choice([-1, 1, 5])) % 16))
        if rng.random() < 0.05:
            extra.extend(daq_frames((counter - 1) % 16, [rng.randint(-32768, 32767) for _ in range(6)]))
        if rng.random() < 0.05:  # a second fresh one with other values: the first one counts
            extra.append(enc(0, counts[0] + 12345, counter))
            extra.append(daq_frames(counter, [1, 2, 3, 4, 5, 6], [True] * 6)[rng.randrange(2)])
        r = rng.random()
        node = rng.choice(nodes)
        if r < 0.04:
            state = rng.choice(list(NodeState))
            extra.append(encode(messages.HEARTBEAT(node=node, state=state, counter=k % 256, boot=1)))
        elif r < 0.06:
            extra.append(encode(messages.FAULT(node=node, fault_code=rng.choice(list(FaultCode)),
                                               detail=rng.randrange(65536), node_state=NodeState.FAULT)))
        elif r < 0.08:
            extra.append(encode(messages.ESTOP(node=node, asserted=rng.random() < 0.5,
                                               source=rng.choice(list(EstopSource)))))
        elif r < 0.11:  # a node frame of random bytes: an enum out of its table is a bad frame
            name = rng.choice(["HEARTBEAT", "FAULT", "ESTOP"])
            fid = CATALOGUE.frame_id(name, node)
            extra.append((fid, bytes(rng.getrandbits(8) for _ in range(CATALOGUE.spec(name).length))))
        elif r < 0.13:  # unknown: an unconfigured node's ENC_STATE, a host-bound frame, a free id
            other = (CATALOGUE.frame_id("ENC_STATE", 9), frames[0][1] if frames else b"1234")
            host = encode(messages.TORQUE_CMD(0.0, 0.0, 0.0, counter))
            extra.append(rng.choice([other, host, (0x7F0, b"")]))
        for f in extra:
            frames.insert(rng.randrange(len(frames) + 1), f)
        if rng.random() < 0.2:
            rng.shuffle(frames)
        if rng.random() < 0.01:
            frames = []  # a silent cycle
        out.append(frames)
    return out


@needs_core
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_adversarial_sequences_give_the_same_states(seed):
    cfg = load_config()
    got = assert_same_run(cfg, adversarial(cfg, 1500, seed))
    t = got[-1].totals
    # each kind of irregular input really occurred (else the sequence tested less than it claims)
    assert min(t.missing, t.stale, t.duplicate, t.bad, t.unknown, t.faults) > 10, t
    assert sum(bool(s.estops) for s in got) > 10 and sum(bool(s.saturated.any()) for s in got) > 100
    assert sum(not s.wrench_valid for s in got) > 100 and sum(s.wrench_valid for s in got) > 100
    assert sum(not s.nodes[0].enabled for s in got) > 10  # the status bits changed back and forth
    q = np.array([s.counts for s in got])
    assert q[:, 0].max() > WIRE // 2 and q[:, 1].min() < -WIRE // 2  # unwrapped across the 24-bit wrap


@needs_core
def test_ids_and_payloads_of_other_types_are_taken_alike():
    """A transport handing numpy or float ids (equal to the int, so `fid in pending` holds in the
    reference) and bytearray / memoryview payloads (struct.unpack reads them): the same states."""
    cfg = load_config()
    rng = random.Random(5)
    kinds = [int, np.int64, np.uint16, float, np.float64]
    payloads = [bytes, bytearray, memoryview]
    cycles = [[(rng.choice(kinds)(fid), rng.choice(payloads)(data)) for fid, data in frames]
              for frames in adversarial(cfg, 300, 4)]
    got = assert_same_run(cfg, cycles)
    assert sum(s.complete for s in got) > 100


@needs_core
def test_a_whole_run_with_the_python_hal_is_bit_for_bit_the_compiled_one(tmp_path):
    """The closed loop (simulated rig, estimator, controller, supervisor) with only the HAL switched: the
    bus trace and every sample but the wall-clock ones are identical."""
    cfg = load_config()
    runs = {}
    for core in ("compiled", "python"):
        with cores.forcing(core, "hal"):
            assert cores.automatic("hal").startswith(core)
            r = run_experiment(cfg, controller="fs1", out=tmp_path / core)
        assert r.stop.ok, r.stop
        runs[core] = (read_samples(r.folder / RunFolder.SAMPLES), recorded_cycles(r.folder / RunFolder.TRACE))
    (sc, tc), (sp, tp) = runs["compiled"], runs["python"]
    assert tc == tp and len(tc) == 4001
    assert sc.keys() == sp.keys()
    for col in sc:
        if col not in ("compute_us", "late_us"):
            np.testing.assert_array_equal(np.asarray(sc[col], float), np.asarray(sp[col], float), err_msg=col)


# --- which core runs ----------------------------------------------------------------------------------
def test_the_registry_and_core_select_the_path():
    cfg = load_config()
    with cores.forcing("python", "hal"):
        assert Rig(cfg, Replay(cfg, []), core="auto").core == "python (asked for)"
        assert cores.automatic("hal").startswith("python (")
    if BUILT:
        assert Rig(cfg, Replay(cfg, []), core="python").core == "python (asked for)"
        assert Rig(cfg, Replay(cfg, []), core="auto").core == "compiled" or cores.FORCED
        assert Rig(cfg, Replay(cfg, []), core="compiled").core == "compiled"
    else:
        with pytest.raises(RigError, match="not built"):
            Rig(cfg, Replay(cfg, []), core="compiled")
    with pytest.raises(ValueError, match="core must be"):
        Rig(cfg, Replay(cfg, []), core="fast")


def edited_catalogue(tmp_path, old: str, new: str):
    text = Path(CATALOGUE.path).read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "uarm.dbc"
    path.write_text(text.replace(old, new), encoding="utf-8")
    # uncached: the variants must not push the package's own catalogue out of load_catalogue's small cache
    return load_catalogue.__wrapped__(path)


@pytest.mark.parametrize("old, new, why", [
    ("SG_ count : 0|24@1- (1,0) [-8388608|8388607]", "SG_ count : 0|24@1- (1,0) [-8000000|8000000]",
     "ENC_STATE.count's range [-8000000, 8000000] is narrower than its raw range"),
    ("SG_ ch_5 : 16|16@1- (1,0) [-32768|32767]", "SG_ ch_5 : 16|16@1- (0.5,0) [-16384|16383.5]",
     "DAQ_B.ch_5 is a float"),
], ids=["narrow-range", "float-channel"])
def test_a_layout_the_c_does_not_model_falls_back_and_says_why(tmp_path, old, new, why):
    cat = edited_catalogue(tmp_path, old, new)
    assert hal_core.unmodelled(cat.spec("DAQ_B" if "DAQ_B" in why else "ENC_STATE")).startswith(why)
    layout = Layout(load_config())
    hal, core = hal_core.make_hal(layout, "auto", catalogue=cat)
    assert hal is None and why in core and core.startswith("python (")
    if BUILT:
        with pytest.raises(RigError, match="declines this rig: " + why.split("'")[0]):
            hal_core.make_hal(layout, "compiled", catalogue=cat)


def test_the_catalogues_state_frames_are_modelled():
    assert [hal_core.unmodelled(CATALOGUE.spec(n)) for n in ("ENC_STATE", "DAQ_A", "DAQ_B")] == [None] * 3

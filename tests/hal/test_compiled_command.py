"""The TORQUE_CMD the compiled HAL (rig._chal) encodes against the Python reference: MotorDriver.command,
`* scale`, the generated encoder. The same bytes for the same torques and counter, the same clamps counted,
and None (the reference then runs, and raises as it always has) wherever the reference would not give
bytes. Stock cantools reads what goes on the wire. No tolerance: the C does the reference's IEEE double
operations, so equality is required.
"""

from __future__ import annotations

import math
import random
from collections import deque

import cantools
import numpy as np
import pytest

from firmware_protocol import cores
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import NodeState, decode, encode, messages
from firmware_protocol.errors import ProtocolError
from rig.clock import LockstepClock
from rig.errors import RigError
from rig.hal import Rig
from rig.hal import compiled as hal_core
from rig.hal.layout import Layout
from rig.loading import load_config
from rig.transport import Frame, Transport

from .test_compiled_hal import edited_catalogue

BUILT = cores.built("hal")
pytestmark = pytest.mark.skipif(not BUILT, reason=f"rig._chal not built: {cores.automatic('hal')}")
SPEC = CATALOGUE.spec("TORQUE_CMD")
COUNTERS = 1 << SPEC.signal("counter").length


def reference(layout: Layout, torques, counter: int) -> bytes:
    """What Rig.write sends without the C: each drive's command() * scale in its slot, 0.0 in the rest."""
    fields = [0.0] * len(messages.TORQUE_CMD._fields)
    for k, (d, v) in enumerate(zip(layout.drives, torques, strict=True)):
        fields[k] = d.command(v) * d.scale
    fields[-1] = counter
    return encode(messages.TORQUE_CMD(*fields))[1]


def pair():
    """(the C's Hal, the layout whose drives it mirrors, a second layout for the reference)."""
    cfg = load_config()
    mine, ref = Layout(cfg), Layout(cfg)
    hal, core = hal_core.make_hal(mine, "compiled")
    assert core == "compiled"
    return hal, mine, ref


def edge_torques(layout: Layout) -> list[float]:
    """Per drive's quantum s and code limit L: zeros, ties between codes, the limit and either side of it,
    the slot's own range, subnormals, and values whose quotient by s overflows or nearly does."""
    d = layout.drives[0]
    s, top = d.scale, d.code_limit
    out = [0.0, -0.0, 5e-324, -5e-324, 1e-300, s, -s, 1e308, -1e308, 1.7e-304 / s]
    for code in (0, 1, 2, 3, 7, top - 1, top, top + 1, 32767, 32768, 40000):
        for c in (code, -code):
            out += [c * s, (c + 0.5) * s, (c - 0.5) * s, math.nextafter(c * s, math.inf),
                    math.nextafter(c * s, -math.inf), math.nextafter((c + 0.5) * s, math.inf)]
    out += [d.torque_limit, -d.torque_limit, math.nextafter(d.torque_limit, math.inf),
            math.nextafter(-d.torque_limit, -math.inf), d.torque_limit + s / 2, -d.torque_limit - s / 2]
    return out


def test_every_code_and_edge_value_gives_the_reference_bytes_and_clamps():
    hal, mine, ref = pair()
    n = len(mine.drives)
    rng = random.Random(11)
    values = edge_torques(ref)
    values += [c * mine.drives[0].scale for c in range(-mine.drives[0].code_limit - 3,
                                                        mine.drives[0].code_limit + 4)]
    values += [rng.uniform(-2, 2) * mine.drives[0].torque_limit for _ in range(5000)]
    checked = 0
    for k, v in enumerate(values):
        torques = tuple(values[(k + j * 7919) % len(values)] if j else v for j in range(n))
        counter = k % COUNTERS
        before = [d.clamps for d in ref.drives]
        try:
            want = reference(ref, torques, counter)
        except OverflowError:  # round() of an infinite quotient: the C must leave it to the reference
            assert hal.torque(torques, counter) is None, torques
            continue
        got = hal.torque(torques, counter)
        assert got == want, (torques, counter, got, want)
        counted = [d.clamps - b for d, b in zip(ref.drives, before, strict=True)]
        assert counted == [hal.clamped >> i & 1 for i in range(n)], torques
        checked += 1
    assert checked > 5000


def test_the_clamp_mask_counts_what_the_reference_counts():
    hal, mine, ref = pair()
    top = ref.drives[0].torque_limit
    s = ref.drives[0].scale
    for torques in [(0.0, 0.0, 0.0), (3 * top, 0.0, -3 * top), (top, -top, top + s), (0.0, 10.0, 0.0),
                    (top + s / 2, -top - s / 2, 0.4 * s)]:
        torques = torques[: len(ref.drives)]
        before = [d.clamps for d in ref.drives]
        want = reference(ref, torques, 5)
        assert hal.torque(torques, 5) == want
        counted = [d.clamps - b for d, b in zip(ref.drives, before, strict=True)]
        assert counted == [hal.clamped >> i & 1 for i in range(len(ref.drives))], torques


@pytest.mark.parametrize("torques, counter", [
    ((math.nan, 0.0, 0.0), 0), ((0.0, math.inf, 0.0), 1), ((0.0, 0.0, -math.inf), 2),  # refused
    ((1e305, 0.0, 0.0), 3),  # round() of an infinite quotient raises in the reference
    ((0, 0.0, 0.0), 4), ((True, 0.0, 0.0), 4), ((np.float64(0.1), 0.0, 0.0), 4),  # not floats
    ((0.0, 0.0), 5), ((0.0, 0.0, 0.0, 0.0), 5),  # not one per drive
    ((0.0, 0.0, 0.0), COUNTERS), ((0.0, 0.0, 0.0), -1), ((0.0, 0.0, 0.0), 2**70),  # not a counter
    ((0.0, 0.0, 0.0), 3.0),
])
def test_what_the_c_does_not_take_is_left_to_the_reference(torques, counter):
    hal, _, _ = pair()
    assert hal.torque((0.1, 0.2, 0.3), 1) is not None
    clamped = hal.clamped
    assert hal.torque(torques, counter) is None
    assert hal.clamped == clamped  # nothing changed
    # arrays that are not a contiguous 1-D float64 of one per drive: the reference converts them
    for array in (np.zeros(3, dtype=np.float32), np.zeros(3, dtype=np.int64), np.zeros((3, 1)),
                  np.zeros(6)[::2], np.zeros(3, dtype=">f8"), np.zeros(2), np.array([0.0, np.nan, 0.0])):
        assert hal.torque(array, 0) is None, array
        assert hal.clamped == clamped


def test_a_float64_array_gives_the_bytes_and_clamps_of_the_same_floats():
    """What a user's controller hands Rig.write (numpy arrays) takes the compiled path too."""
    hal, _, _ = pair()
    top = load_config().joints[0].motor.torque_limit
    rng = np.random.default_rng(7)
    for k in range(500):
        tau = rng.uniform(-1.5 * top, 1.5 * top, 3)
        as_floats = hal.torque(tuple(tau.tolist()), k % COUNTERS)
        mask = hal.clamped
        assert as_floats is not None
        frozen = tau.copy()
        frozen.setflags(write=False)  # the supervisor's arrays are read-only
        assert hal.torque(frozen, k % COUNTERS) == as_floats and hal.clamped == mask


class Recorder(Transport):
    """In memory: records what the host sends; heartbeats at start and after any NMT, no state frames."""

    name = "recorder"

    def __init__(self, cfg) -> None:
        super().__init__()
        self.sent: list[tuple[int, bytes]] = []
        self._queue: deque[Frame] = deque()
        self._nodes = [j.node_id for j in cfg.joints] + [cfg.sensor.node_id]
        self._beat(NodeState.READY)

    def _beat(self, state: NodeState) -> None:
        self._queue.extend(Frame(*encode(messages.HEARTBEAT(node=n, state=state, counter=0, boot=1)), 0.0)
                           for n in self._nodes)

    def send(self, frame_id: int, data: bytes) -> None:
        self.sent.append((frame_id, data))
        if frame_id == CATALOGUE.frame_id("NMT"):
            self._beat(NodeState.OPERATIONAL)

    def recv(self, timeout: float) -> Frame | None:
        return self._queue.popleft() if self._queue else None

    def _close(self) -> None:
        pass


def writes(core: str, inputs: list) -> tuple[list, list, list]:
    cfg = load_config()
    transport = Recorder(cfg)
    outcomes = []
    with Rig(cfg, transport, clock=LockstepClock(cfg.timing), core=core) as rig:
        rig.configure()
        rig.activate()
        clamps = []
        for tau in inputs:
            state = rig.cycle()
            try:
                rig.write(tau)
                outcomes.append("sent")
            except (RigError, ProtocolError, OverflowError) as exc:
                outcomes.append(f"{type(exc).__name__}: {exc}")
            clamps.append((state.totals.torque_clamps, [d.clamps for d in rig._w.drives]))
    return transport.sent, outcomes, clamps


def test_rig_write_sends_the_same_frames_counts_the_same_clamps_and_raises_the_same():
    """Tuples, lists, arrays, ints; clamped ones; refused ones (non-finite, wrong shape, an overflowing
    quotient): the whole frame sequence, every outcome and the clamp totals agree."""
    top = load_config().joints[0].motor.torque_limit
    rng = np.random.default_rng(3)
    inputs: list = [tuple(float(v) for v in rng.uniform(-1.5 * top, 1.5 * top, 3)) for _ in range(300)]
    inputs += [[0.1, -0.2, 0.3], np.array([0.5, -0.5, 2 * top]), (1, 0, -1), (0.0, math.nan, math.inf),
               (1e305, 0.0, 0.0), (0.0, 0.0), np.zeros((3, 1)), (-0.0, -0.0, -0.0), (top, -top, top)]
    c, p = writes("compiled", inputs), writes("python", inputs)
    assert c == p
    sent, outcomes, clamps = c
    assert outcomes.count("sent") > 300 and any(o.startswith("RigError: write: non-finite") for o in outcomes)
    assert clamps[-1][0] == sum(clamps[-1][1]) > 50  # the uniform draws beyond the limit were clamped


def test_stock_cantools_reads_the_commands_the_c_encodes():
    hal, mine, ref = pair()
    db = cantools.database.load_file(str(CATALOGUE.path))
    rng = random.Random(2)
    top = mine.drives[0].torque_limit
    for k in range(500):
        torques = tuple(rng.uniform(-1.2 * top, 1.2 * top) for _ in mine.drives)
        payload = hal.torque(torques, k % COUNTERS)
        got = db.decode_message(SPEC.base_id, payload, scaling=False)
        codes = [d.command(v) for d, v in zip(ref.drives, torques, strict=True)]
        assert [got[s.name] for s in SPEC.slot_signals[: len(codes)]] == codes
        assert got["counter"] == k % COUNTERS
        assert decode(SPEC.base_id, payload) == decode(*encode(messages.TORQUE_CMD(
            *[c * d.scale for c, d in zip(codes, ref.drives, strict=True)], counter=k % COUNTERS)))


@pytest.mark.parametrize("old, new, why", [
    ("(0.0001,0) [-3.2768|3.2767]", "(0.0001,0.5) [-2.7768|3.7767]",  # every slot: they share one layout
     "TORQUE_CMD.torque_1 is a 16-bit float (scale 0.0001, offset 0.5)"),
    ("SG_ counter : 48|4@1+ (1,0) [0|15] \"\" JOINT", "SG_ counter : 48|4@1+ (1,0) [0|9] \"\" JOINT",
     "TORQUE_CMD.counter is not an unsigned integer over its whole raw range"),
], ids=["offset", "narrow-counter"])
def test_a_command_layout_the_c_does_not_encode_falls_back_and_says_why(tmp_path, old, new, why):
    cat = edited_catalogue(tmp_path, old, new)
    assert hal_core.unmodelled_command(cat.spec("TORQUE_CMD"), 3) == why
    hal, core = hal_core.make_hal(Layout(load_config()), "auto", catalogue=cat)
    assert hal is None and core == f"python (the compiled HAL declines: {why})"


def test_the_catalogues_command_is_modelled():
    assert hal_core.unmodelled_command(SPEC, 3) is None

"""What one frame costs between the host and the simulated rig in lockstep, and where it goes.

    .venv/bin/python bench/bus.py [--cycles N] [--batches B]

1. python-can's API alone, µs a frame: one bus sends, another bus of the channel receives, for stock
   `virtual` and for `uarm-sim` (nodes that answer nothing).
2. The lockstep cycle through the host's transport (CanTransport): SYNC out, the 5 state frames in,
   TORQUE_CMD out, i.e. 7 frames; µs a frame = µs a cycle / 7.
   - `uarm-sim` with a replay rig: the real SimRig's answers recorded beforehand, handed back at once,
     so what is left is the bus's own cost (the interface, the channel, the transport);
   - `uarm-sim` with the real SimRig (compiled core if built): the same plus the nodes' work;
   - stock `virtual`: the host's transport on one bus, the bench playing the rig on another bus of
     the channel (it receives SYNC and TORQUE_CMD and sends the 5 recorded answers): both ends of
     every frame, as the in-process channel does them;
   each without a tap and with the run's bus trace (rig.experiment.trace.BusTrace, one commit a cycle).
3. The split of 2 (replay rig, no tap): each stage timed alone, in a loop over the same objects and
   frames (the loop's own call taken out); µs each, how often a cycle has it, µs a frame; the stages'
   sum beside the whole (near it, not equal: a stage alone and inside the cycle meets other caches).

Timing: this thread's CPU time (time descheduled is not the bus's; everything measured runs in this
thread), the GC paused. The cases of a section run interleaved, batch after batch in turn (B batches
of N cycles or N x 7 frames each), so a change in the machine's load falls on all of them alike; each
figure is the median of its batches. The machine figure and the load average are printed with them.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import can
import machine as machine_figure

from firmware_protocol import codec
from firmware_protocol.codec import encode, messages
from rig.loading import load_config
from rig.transport import CanTransport
from rig.transport.message import frame as message_frame
from sim_backend.can_interface import Channel, register, unregister
from sim_backend.simrig import SimRig

FRAMES_PER_CYCLE = 7  # SYNC out, 3 ENC_STATE + DAQ_A + DAQ_B in, TORQUE_CMD out
SYNCS = [encode(messages.SYNC(counter=k)) for k in range(16)]
TORQUE = [encode(messages.TORQUE_CMD(torque_1=0.0, torque_2=0.0, torque_3=0.0, counter=k)) for k in range(16)]

Body = Callable[[int], None]


def operational_rig() -> SimRig:
    """A SimRig booted, drives enabled and brakes off: a SYNC gets its 5 state frames."""
    rig = SimRig(load_config(), seed=0)
    rig.boot(0.0)
    for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
        rig.handle(*encode(messages.NMT(cmd, 0)))
    return rig


def recorded_answers() -> dict[bytes, list[tuple[int, bytes]]]:
    """SYNC payload -> the real rig's answer to it (counters 0..15)."""
    rig = operational_rig()
    out = {}
    for k in range(16):
        out[SYNCS[k][1]] = rig.handle(*SYNCS[k])
        rig.handle(*TORQUE[k])
    if any(len(a) != 5 for a in out.values()):
        raise SystemExit("the simulated rig did not answer every SYNC with 5 frames")
    return out


class ReplayRig:
    """Nodes that answer a SYNC with the recorded frames and take everything else silently."""

    heartbeat_period_s = 0.1

    def __init__(self, answers: dict[bytes, list[tuple[int, bytes]]]) -> None:
        self.answers = answers
        self.syncs = 0
        self._sync_id = SYNCS[0][0]

    def boot(self, now_s: float) -> list:
        return []

    def idle(self, now_s: float) -> list:
        return []

    def handle(self, frame_id: int, data: bytes, **kw: object) -> list:
        if frame_id == self._sync_id:
            self.syncs += 1
            return self.answers[data]
        return []


def interleaved(cases: dict[str, tuple[Body, int]], n: int, count: int) -> dict[str, float]:
    """label -> median µs per unit over `count` batches of body(n); per = units in one body iteration."""
    times: dict[str, list[float]] = {label: [] for label in cases}
    gc.collect()
    gc.disable()
    try:
        for body, _ in cases.values():
            body(min(n, 1000))  # warm-up
        for _ in range(count):
            for label, (body, per) in cases.items():
                t0 = time.thread_time_ns()
                body(n)
                times[label].append((time.thread_time_ns() - t0) / 1e3 / (n * per))
    finally:
        gc.enable()
    return {label: statistics.median(ts) for label, ts in times.items()}


def lockstep_loop(transport: CanTransport, commit: Callable[[], None] | None) -> Body:
    send, recv = transport.send, transport.recv

    def body(n: int) -> None:
        for i in range(n):
            send(*SYNCS[i & 15])
            for _ in range(5):
                if recv(0.5) is None:
                    raise SystemExit("an answer is missing: the bus lost a frame")
            send(*TORQUE[i & 15])
            if commit is not None:
                commit()

    return body


@contextlib.contextmanager
def sim_transport(rig, label: str) -> Iterator[CanTransport]:
    """The host's CanTransport on a uarm-sim channel of its own with `rig` as the nodes, operational."""
    ch = f"bench-{label}-{os.getpid()}"
    channel = Channel(ch, rig)
    register(channel)
    transport = CanTransport(can.Bus(interface="uarm-sim", channel=ch), name=f"uarm-sim:{ch}")
    try:
        for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
            transport.send(*encode(messages.NMT(cmd, 0)))
        while transport.recv(0.0) is not None:  # boot heartbeats and the answers to NMT
            pass
        yield transport
    finally:
        transport.close()
        unregister(channel)


def traced(stack: contextlib.ExitStack, transport: CanTransport, tmp: str) -> Callable[[], None]:
    """The run's bus trace as the transport's tap; returns its per-cycle commit."""
    from rig.experiment.trace import BusTrace

    trace = stack.enter_context(BusTrace(Path(tmp) / f"{transport.name.replace(':', '_')}.log"))
    transport.tap = trace
    return trace.commit


def virtual_loop(transport: CanTransport, peer: can.BusABC, replies: dict[bytes, list[can.Message]],
                 commit: Callable[[], None] | None) -> Body:
    """The cycle over stock virtual: the bench is the rig, on the peer bus."""
    send, recv, psend, precv = transport.send, transport.recv, peer.send, peer.recv

    def body(k: int) -> None:
        for i in range(k):
            send(*SYNCS[i & 15])
            sync = precv(0.5)
            for m in replies[bytes(sync.data)]:
                psend(m)
            for _ in range(5):
                if recv(0.5) is None:
                    raise SystemExit("virtual: an answer is missing")
            send(*TORQUE[i & 15])
            if precv(0.5) is None:
                raise SystemExit("virtual: the TORQUE_CMD did not arrive")
            if commit is not None:
                commit()

    return body


def lockstep(answers: dict[bytes, list[tuple[int, bytes]]], n: int, count: int) -> dict[str, float]:
    """Section 2: µs a frame of the transport cycle, six cases interleaved."""
    replies = {k: [can.Message(arbitration_id=f, data=d, is_extended_id=False) for f, d in v]
               for k, v in answers.items()}
    cases: dict[str, tuple[Body, int]] = {}
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        for label, make_rig in (("replay", lambda: ReplayRig(answers)), ("real", operational_rig)):
            for tap in (False, True):
                transport = stack.enter_context(sim_transport(make_rig(), f"{label}-{int(tap)}"))
                commit = traced(stack, transport, tmp) if tap else None
                cases[f"{label} {'trace' if tap else 'bare'}"] = (lockstep_loop(transport, commit),
                                                                  FRAMES_PER_CYCLE)
        for tap in (False, True):
            ch = f"bench-virtual-{int(tap)}-{os.getpid()}"
            peer = can.Bus(interface="virtual", channel=ch)
            stack.callback(peer.shutdown)
            transport = CanTransport(can.Bus(interface="virtual", channel=ch), name=f"virtual:{ch}")
            stack.callback(transport.close)
            commit = traced(stack, transport, tmp) if tap else None
            cases[f"virtual {'trace' if tap else 'bare'}"] = (virtual_loop(transport, peer, replies, commit),
                                                              FRAMES_PER_CYCLE)
        return interleaved(cases, n, count)


def api_per_frame(n: int, count: int) -> tuple[float, float]:
    """Section 1: python-can alone, tx.send(msg) + rx.recv(0) on two buses of one channel."""
    msg = can.Message(arbitration_id=0x181, data=bytes(4), is_extended_id=False)

    def loop(tx: can.BusABC, rx: can.BusABC) -> Body:
        send, recv = tx.send, rx.recv

        def body(k: int) -> None:
            for _ in range(k):
                send(msg)
                if recv(0.0) is None:
                    raise SystemExit("the receiving bus got nothing")
        return body

    ch = f"bench-api-{os.getpid()}"
    channel = Channel(ch, ReplayRig({}))
    register(channel)
    buses = [can.Bus(interface="virtual", channel=ch), can.Bus(interface="virtual", channel=ch),
             can.Bus(interface="uarm-sim", channel=ch), can.Bus(interface="uarm-sim", channel=ch)]
    try:
        cases = {"virtual": (loop(buses[0], buses[1]), 1), "uarm-sim": (loop(buses[2], buses[3]), 1)}
        got = interleaved(cases, n, count)
    finally:
        for bus in buses:
            bus.shutdown()
        unregister(channel)
    return got["virtual"], got["uarm-sim"]


def split(answers: dict[bytes, list[tuple[int, bytes]]], n: int, count: int) -> list[tuple[str, float, int]]:
    """Section 3: (stage, µs per occurrence, occurrences a cycle), the replay-rig cycle taken apart."""
    sync_data = SYNCS[3][1]
    tq_id, tq_data = TORQUE[3]
    reply = answers[sync_data]
    make = message_frame
    real = operational_rig()
    with sim_transport(ReplayRig(answers), "split") as transport:
        bus = transport._bus
        channel, queue, name, info = bus._channel, bus._queue, transport.name, bus.channel_info
        tq_msg = make(tq_id, tq_data, 0.0, name, False)  # positional, as the transport and channel call it
        chunk = [make(f, d, 1.0, info) for f, d in reply] * 200  # 1000 frames

        def repeat(fn: Callable[[], object]) -> Body:
            def body(k: int) -> None:
                for _ in range(k):
                    fn()
            return body

        def queued(recv: Callable[[float], object]) -> Body:
            def body(k: int) -> None:  # k // 1000 refills of the deque: ~2 ns a frame
                for _ in range(k // 1000):
                    queue.extend(chunk)
                    for _ in range(1000):
                        recv(0.5)
            return body

        def deliver() -> None:
            channel._deliver(reply)
            queue.clear()

        def handle(k: int) -> None:
            h = real.handle
            for i in range(k):
                h(*SYNCS[i & 15])
                h(*TORQUE[i & 15])

        m = max(1000, n - n % 1000)
        got = interleaved({
            "send": (repeat(lambda: transport.send(tq_id, tq_data)), 1),
            "made": (repeat(lambda: make(tq_id, tq_data, 0.0, name, False)), 1),
            "bus.send": (repeat(lambda: bus.send(tq_msg, 0.1)), 1),
            "deliver": (repeat(deliver), len(reply)),
            "made reply": (repeat(lambda: [make(f, d, 1.0, info) for f, d in reply]), len(reply)),
            "recv": (queued(transport.recv), m / n),
            "bus.recv": (queued(bus.recv), m / n),
            "handle": (handle, 1),
            "loop": (repeat(lambda: None), 1),  # the lambda call of repeat(), taken out of its stages
        }, n, count)
    loop = got.pop("loop")
    for key in ("send", "made", "bus.send"):
        got[key] -= loop
    for key in ("deliver", "made reply"):
        got[key] -= loop / len(reply)
    return [
        ("CanTransport.send, whole", got["send"], 2),
        ("  message made (CheapCopyMessage)", got["made"], 2),
        ("  SimBus.send -> Channel.transmit (nodes: replay)", got["bus.send"], 2),
        ("  rest: clock, counters, tap check", got["send"] - got["made"] - got["bus.send"], 2),
        ("Channel delivers an answer (made, queued, wake)", got["deliver"], 5),
        ("  of which the message made", got["made reply"], 5),
        ("CanTransport.recv, whole", got["recv"], 5),
        ("  SimBus.recv (frame already queued)", got["bus.recv"], 5),
        ("  rest: is_rx, tap check, kind checks, Frame", got["recv"] - got["bus.recv"], 5),
        ("SimRig.handle SYNC + TORQUE_CMD (the nodes, not the bus)", got["handle"], 1),
    ]


def machine() -> str:
    return (f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
            f"python-can {can.__version__}; {machine_figure.line()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=400, help="cycles (or frames / 7) in a batch")
    parser.add_argument("--batches", type=int, default=25)
    args = parser.parse_args()
    n, count = args.cycles, args.batches
    print(machine())
    answers = recorded_answers()
    stock, ours = api_per_frame(n * FRAMES_PER_CYCLE, count)
    print("\n1. python-can API alone, tx.send + rx.recv(0) on two buses of a channel, µs a frame (median)")
    print(f"   {'stock virtual':<44} {stock:7.2f}")
    print(f"   {'uarm-sim':<44} {ours:7.2f}   ({stock / ours:.1f}x less)")
    got = lockstep(answers, n, count)
    print("\n2. lockstep cycle through CanTransport (7 frames), µs a frame (median); goal <= 2")
    print(f"   {'':<44} {'no tap':>7} {'trace':>7}")
    for label, what in (("replay", "uarm-sim, replay rig (the bus alone)"),
                        ("real", "uarm-sim, real SimRig (bus + nodes)"),
                        ("virtual", "stock virtual, the bench as the rig")):
        print(f"   {what:<44} {got[label + ' bare']:7.2f} {got[label + ' trace']:7.2f}")
    print(f"   {'stock virtual / uarm-sim replay':<44} {got['virtual bare'] / got['replay bare']:6.1f}x "
          f"{got['virtual trace'] / got['replay trace']:6.1f}x")
    rows = split(answers, n * FRAMES_PER_CYCLE, count)
    print("\n3. split of the replay-rig cycle (no tap), each stage alone, median")
    print(f"   {'stage':<58} {'µs each':>8} {'x/cycle':>8} {'µs/frame':>9}")
    total = 0.0
    for label, us, times in rows:
        per_frame = us * times / FRAMES_PER_CYCLE
        print(f"   {label:<58} {us:8.2f} {times:8d} {per_frame:9.2f}")
        if not label.startswith((" ", "SimRig")):
            total += per_frame
    print(f"   {'sum of the bus stages (send, deliver, recv)':<58} {'':>8} {'':>8} {total:9.2f}   "
          f"(whole: {got['replay bare']:.2f})")
    print("\n" + machine())


if __name__ == "__main__":
    main()

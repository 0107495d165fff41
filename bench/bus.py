"""What one frame costs between the host and the simulated rig in lockstep, and where it goes.

    .venv/bin/python bench/bus.py [--cycles N] [--batches B]

1. python-can's API alone, µs a frame: one bus sends, another bus of the channel receives, for stock
   `virtual` and for `uarm-sim` (nodes that answer nothing), measured the same way in this run.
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
   frames, µs per cycle and per frame; their sum beside the whole.
Each figure is the median over B batches of N cycles (or frames), in the thread's CPU time, with the GC
paused inside a batch.
The machine figure (`timeit sum(range(1000))`) and the load average are printed with them.
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import statistics
import tempfile
import time
import timeit
from collections.abc import Callable
from pathlib import Path

import can

from firmware_protocol import codec
from firmware_protocol.codec import encode, messages
from rig.loading import load_config
from rig.transport import CanTransport
from rig.transport.message import CheapCopyMessage
from sim_backend.can_interface import Channel, register, unregister
from sim_backend.rig import SimRig

FRAMES_PER_CYCLE = 7  # SYNC out, 3 ENC_STATE + DAQ_A + DAQ_B in, TORQUE_CMD out
SYNCS = [encode(messages.SYNC(counter=k)) for k in range(16)]
TORQUE = [encode(messages.TORQUE_CMD(torque_1=0.0, torque_2=0.0, torque_3=0.0, counter=k))
          for k in range(16)]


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


def batches(body: Callable[[int], None], n: int, count: int, per: int) -> float:
    """Median over `count` batches of body(n), in µs per unit (per = units in one call of the loop).

    Timed in this thread's CPU time, not wall time: on a machine shared with other jobs, the time this
    thread spends descheduled is not the bus's (everything measured runs in this thread)."""
    out = []
    gc.collect()
    gc.disable()
    try:
        body(min(n, 1000))  # warm-up
        for _ in range(count):
            t0 = time.thread_time_ns()
            body(n)
            out.append((time.thread_time_ns() - t0) / 1e3 / (n * per))
    finally:
        gc.enable()
    return statistics.median(out)


def lockstep_loop(transport: CanTransport, commit: Callable[[], None] | None) -> Callable[[int], None]:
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


def with_tap(transport: CanTransport, tmp: str, run: Callable[[Callable[[], None] | None], float]) -> float:
    from rig.experiment.trace import BusTrace

    with BusTrace(Path(tmp) / "bus.log") as trace:
        transport.tap = trace
        try:
            return run(trace.commit)
        finally:
            transport.tap = None


def api_per_frame(n: int, count: int) -> tuple[float, float]:
    """python-can alone: tx.send(msg) + rx.recv(0) on two buses of one channel."""
    msg = can.Message(arbitration_id=0x181, data=bytes(4), is_extended_id=False)

    def loop(tx: can.BusABC, rx: can.BusABC) -> Callable[[int], None]:
        send, recv = tx.send, rx.recv

        def body(k: int) -> None:
            for _ in range(k):
                send(msg)
                if recv(0.0) is None:
                    raise SystemExit("the receiving bus got nothing")
        return body

    ch = f"bench-api-{os.getpid()}"
    tx = can.Bus(interface="virtual", channel=ch)
    rx = can.Bus(interface="virtual", channel=ch)
    try:
        stock = batches(loop(tx, rx), n, count, 1)
    finally:
        tx.shutdown()
        rx.shutdown()
    channel = Channel(ch, ReplayRig({}))
    register(channel)
    tx = can.Bus(interface="uarm-sim", channel=ch)
    rx = can.Bus(interface="uarm-sim", channel=ch)
    try:
        ours = batches(loop(tx, rx), n, count, 1)
    finally:
        tx.shutdown()
        rx.shutdown()
        unregister(channel)
    return stock, ours


def lockstep_uarm(rig, n: int, count: int, tmp: str) -> tuple[float, float]:
    """µs a frame of the transport cycle over uarm-sim with `rig` as the nodes: (no tap, bus trace)."""
    ch = f"bench-lockstep-{os.getpid()}-{time.monotonic_ns()}"
    channel = Channel(ch, rig)
    register(channel)
    bus = can.Bus(interface="uarm-sim", channel=ch)
    transport = CanTransport(bus, name=f"uarm-sim:{ch}")
    try:
        for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):  # the nodes operational
            transport.send(*encode(messages.NMT(cmd, 0)))
        while transport.recv(0.0) is not None:  # boot heartbeats and the answers to NMT
            pass
        bare = batches(lockstep_loop(transport, None), n, count, FRAMES_PER_CYCLE)
        tapped = with_tap(transport, tmp, lambda commit: batches(lockstep_loop(transport, commit), n, count,
                                                                 FRAMES_PER_CYCLE))
    finally:
        transport.close()
        unregister(channel)
    return bare, tapped


def lockstep_virtual(answers: dict[bytes, list[tuple[int, bytes]]], n: int, count: int,
                     tmp: str) -> tuple[float, float]:
    """The same cycle over stock virtual: the bench is the rig, on a second bus of the channel."""
    ch = f"bench-virtual-{os.getpid()}"
    peer = can.Bus(interface="virtual", channel=ch)
    transport = CanTransport(can.Bus(interface="virtual", channel=ch), name=f"virtual:{ch}")
    replies = {k: [can.Message(arbitration_id=f, data=d, is_extended_id=False) for f, d in v]
               for k, v in answers.items()}

    def loop(commit: Callable[[], None] | None) -> Callable[[int], None]:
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

    try:
        bare = batches(loop(None), n, count, FRAMES_PER_CYCLE)
        tapped = with_tap(transport, tmp, lambda commit: batches(loop(commit), n, count, FRAMES_PER_CYCLE))
    finally:
        transport.close()
        peer.shutdown()
    return bare, tapped


def split(answers: dict[bytes, list[tuple[int, bytes]]], n: int, count: int) -> list[tuple[str, float, int]]:
    """(stage, µs per occurrence, occurrences a cycle): the replay-rig cycle taken apart."""
    ch = f"bench-split-{os.getpid()}"
    rig = ReplayRig(answers)
    channel = Channel(ch, rig)
    register(channel)
    bus = can.Bus(interface="uarm-sim", channel=ch)
    transport = CanTransport(bus, name=f"uarm-sim:{ch}")
    name = transport.name
    queue = bus._queue
    make = CheapCopyMessage.frame
    sync_id, sync_data = SYNCS[3]
    tq_id, tq_data = TORQUE[3]
    reply = answers[sync_data]
    real = operational_rig()
    rows: list[tuple[str, float, int]] = []
    try:
        while transport.recv(0.0) is not None:
            pass

        def make_sent(k: int) -> None:
            for _ in range(k):
                make(tq_id, tq_data, is_fd=False, is_rx=False, channel=name)
        made = batches(make_sent, n, count, 1)

        tq_msg = make(tq_id, tq_data, is_fd=False, is_rx=False, channel=name)

        def bus_send(k: int) -> None:
            send = bus.send
            for _ in range(k):
                send(tq_msg, timeout=0.1)
        sent = batches(bus_send, n, count, 1)

        def transport_send(k: int) -> None:
            send = transport.send
            for _ in range(k):
                send(tq_id, tq_data)
        whole_send = batches(transport_send, n, count, 1)

        def deliver(k: int) -> None:
            d = channel._deliver
            for _ in range(k):
                d(reply)
                queue.clear()
        delivered = batches(deliver, n, count, len(reply))

        def deliver_make(k: int) -> None:
            stamp, info = time.time(), bus.channel_info
            for _ in range(k):
                for f, d in reply:
                    make(f, d, timestamp=stamp, channel=info)
        made_reply = batches(deliver_make, n, count, len(reply))

        chunk = [make(f, d, timestamp=1.0, channel=bus.channel_info) for f, d in reply] * 200  # 1000

        def queued(recv: Callable[[float], object]) -> Callable[[int], None]:
            def body(k: int) -> None:  # k // 1000 chunks; refilling the deque costs ~2 ns a frame
                for _ in range(k // 1000):
                    queue.extend(chunk)
                    for _ in range(1000):
                        recv(0.5)
            return body
        m = max(1000, n - n % 1000)
        got = batches(queued(bus.recv), m, count, 1)
        whole_recv = batches(queued(transport.recv), m, count, 1)

        def handle(k: int) -> None:
            h = real.handle
            for i in range(k):
                h(*SYNCS[i & 15])
                h(*TORQUE[i & 15])
        handled = batches(handle, n, count, 1)
    finally:
        transport.close()
        unregister(channel)
    rows.append(("CanTransport.send, whole", whole_send, 2))
    rows.append(("  message made (CheapCopyMessage)", made, 2))
    rows.append(("  SimBus.send -> Channel.transmit (nodes: replay)", sent, 2))
    rows.append(("  rest: counters, tap check", whole_send - made - sent, 2))
    rows.append(("Channel delivers an answer (made, queued, wake)", delivered, 5))
    rows.append(("  of which the message made", made_reply, 5))
    rows.append(("CanTransport.recv, whole", whole_recv, 5))
    rows.append(("  SimBus.recv (frame already queued)", got, 5))
    rows.append(("  rest: is_rx, tap check, kind checks, Frame", whole_recv - got, 5))
    rows.append(("SimRig.handle SYNC + TORQUE_CMD (the nodes, not the bus)", handled, 1))
    return rows


def machine() -> str:
    t = min(timeit.repeat("sum(range(1000))", number=2000, repeat=5)) / 2000 * 1e6
    load = os.getloadavg()
    return (f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
            f"{platform.python_version()}, python-can {can.__version__}; timeit sum(range(1000)) {t:.1f} µs; "
            f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000, help="cycles (or frames x 7) in a batch")
    parser.add_argument("--batches", type=int, default=7)
    args = parser.parse_args()
    n, count = args.cycles, args.batches
    print(machine())
    answers = recorded_answers()
    stock, ours = api_per_frame(n * FRAMES_PER_CYCLE, count)
    print("\n1. python-can API alone, tx.send + rx.recv(0) on two buses of a channel, µs a frame (median)")
    print(f"   {'stock virtual':<44} {stock:7.2f}")
    print(f"   {'uarm-sim':<44} {ours:7.2f}   ({stock / ours:.1f}x less)")
    with tempfile.TemporaryDirectory() as tmp:
        rb, rt = lockstep_uarm(ReplayRig(answers), n, count, tmp)
        sb, st = lockstep_uarm(operational_rig(), n, count, tmp)
        vb, vt = lockstep_virtual(answers, n, count, tmp)
    print("\n2. lockstep cycle through CanTransport (7 frames), µs a frame (median); goal <= 2")
    print(f"   {'':<44} {'no tap':>7} {'trace':>7}")
    print(f"   {'uarm-sim, replay rig (the bus alone)':<44} {rb:7.2f} {rt:7.2f}")
    print(f"   {'uarm-sim, real SimRig (bus + nodes)':<44} {sb:7.2f} {st:7.2f}")
    print(f"   {'stock virtual, the bench as the rig':<44} {vb:7.2f} {vt:7.2f}   "
          f"({vb / rb:.1f}x / {vt / rt:.1f}x the replay figures)")
    rows = split(answers, n * FRAMES_PER_CYCLE, count)
    print("\n3. split of the replay-rig cycle (no tap), each stage alone, median")
    print(f"   {'stage':<58} {'µs each':>8} {'x/cycle':>8} {'µs/frame':>9}")
    total = 0.0
    for label, us, times in rows:
        per_frame = us * times / FRAMES_PER_CYCLE
        print(f"   {label:<58} {us:8.2f} {times:8d} {per_frame:9.2f}")
        if not label.startswith(" ") and not label.startswith("SimRig"):
            total += per_frame
    print(f"   {'sum of the bus stages (send, deliver, recv)':<58} {'':>8} {'':>8} {total:9.2f}   "
          f"(whole: {rb:.2f})")
    print("\n" + machine())


if __name__ == "__main__":
    main()

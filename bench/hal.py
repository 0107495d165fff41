"""The HAL's cycle() alone: the compiled data path (rig._chal) beside the Python reference, in one process.

    .venv/bin/python bench/hal.py [--batches 25] [--cycles 200]

Both Rigs replay the same recorded frames from memory: a Section 7 FS1 run on the simulated rig is made
first, and SYNC k then queues the frames the host received after SYNC k in its bus.log (read back by
python-can's LogReader). So what is timed is the HAL itself: SYNC out, the five state frames in (decode,
counter check, bookkeeping), the encoders, the drives' status, the DAQ conversion and the RigState; no bus,
no simulator. Thread CPU time, the two Rigs interleaved batch by batch, median over the batches of the
per-cycle mean, µs; a `sum(range(1000))` probe is printed beside it (the machine's load moves everything).
"""

from __future__ import annotations

import argparse
import gc
import statistics
import tempfile
import time
from collections import deque

import can
import machine

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import NodeState, encode, messages
from rig.clock import LockstepClock
from rig.experiment.runner import run_experiment
from rig.hal import Rig
from rig.loading import load_config
from rig.runlog import RunFolder
from rig.transport import Frame, Transport

SYNC, NMT = CATALOGUE.frame_id("SYNC"), CATALOGUE.frame_id("NMT")


class Replay(Transport):
    """SYNC k queues cycle k's recorded frames (the recording repeats; its length is a multiple of the
    counter's range, so the counters still match); NMT queues operational heartbeats."""

    name = "replay"

    def __init__(self, cfg, cycles: list[list[Frame]]) -> None:
        super().__init__()
        self._cycles, self._k = cycles, 0
        self._queue: deque[Frame] = deque()
        beat = messages.HEARTBEAT
        self._beats = [Frame(*encode(beat(node=n, state=NodeState.OPERATIONAL, counter=0, boot=1)), 0.0)
                       for n in [*(j.node_id for j in cfg.joints), cfg.sensor.node_id]]
        self._queue.extend(self._beats)

    def send(self, frame_id: int, data: bytes) -> None:
        if frame_id == SYNC:
            self._queue.extend(self._cycles[self._k % len(self._cycles)])
            self._k += 1
        elif frame_id == NMT:
            self._queue.extend(self._beats)

    def recv(self, timeout: float) -> Frame | None:
        return self._queue.popleft() if self._queue else None

    def _close(self) -> None:
        pass


def recorded(cfg) -> list[list[Frame]]:
    with tempfile.TemporaryDirectory() as tmp:
        result = run_experiment(cfg, controller="fs1", out=tmp)
        cycles: list[list[Frame]] = []
        for m in can.LogReader(str(result.folder / RunFolder.TRACE)):
            if not m.is_rx and m.arbitration_id == SYNC:
                cycles.append([])
            elif m.is_rx and cycles:
                cycles[-1].append(Frame(m.arbitration_id, bytes(m.data), 0.0))
    modulo = 1 << CATALOGUE.spec("SYNC").signal("counter").length
    return cycles[: len(cycles) - len(cycles) % modulo]


def batch(rig: Rig, n: int) -> float:
    """Mean thread CPU µs of one cycle() over n cycles."""
    cycle, clock = rig.cycle, time.thread_time_ns
    t0 = clock()
    for _ in range(n):
        cycle()
    return (clock() - t0) / 1e3 / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=25)
    parser.add_argument("--cycles", type=int, default=200)
    args = parser.parse_args()
    cfg = load_config()
    cycles = recorded(cfg)
    rigs = {}
    for core in ("compiled", "python"):
        rig = Rig(cfg, Replay(cfg, cycles), clock=LockstepClock(cfg.timing), core=core)
        rig.configure()
        rig.activate()
        batch(rig, args.cycles)  # warm-up
        rigs[core] = rig
    times: dict[str, list[float]] = {core: [] for core in rigs}
    gc.collect()
    gc.disable()
    try:
        for _ in range(args.batches):
            for core, rig in rigs.items():
                times[core].append(batch(rig, args.cycles))
    finally:
        gc.enable()
    print(f"Rig.cycle() alone over recorded Section 7 frames, µs a cycle (thread CPU, median of "
          f"{args.batches} batches of {args.cycles}; {machine.line()})")
    med = {core: statistics.median(ts) for core, ts in times.items()}
    for core, rig in rigs.items():
        print(f"  {core:<9} {med[core]:8.2f}   ({rig.core})")
    print(f"  python / compiled {med['python'] / med['compiled']:.2f}x")
    for rig in rigs.values():
        rig.close()


if __name__ == "__main__":
    main()

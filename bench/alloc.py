"""What the loop allocates after activation, per cycle: the Section 7 run, compiled and Python cores.

    .venv/bin/python bench/alloc.py [--cycles 3000] [--warmup 200]

Each measurement is a run_experiment of its own (lockstep, the simulated rig, FS1), in a process of its
own, with a publisher whose on_row the loop calls once a cycle, after activation: from one call to the
next is exactly one cycle (HAL read, estimate, supervise, control, the torque frame, the record's row,
the trace's commit). Per cycle it reads
- `blocks`: sys.getallocatedblocks(), the interpreter's allocated blocks: their change over a cycle is
  what the cycle left allocated (a leak, a list that grows, a cache that fills);
- `faults`: the thread's minor page faults (getrusage RUSAGE_THREAD): memory first touched, which locked
  memory (`--realtime`) exists to take out of the loop; measured unlocked and locked (mlockall as the run
  does it, before activation; needs root, CAP_IPC_LOCK or an unlimited memlock limit);
  and of those, the faults on a new 4 KiB page of the record (samples.bin, a shared file mapping given
  back from the lock: the kernel write-protects a clean shared page, so the first row stored into each
  page faults once, locked or not);
- with tracemalloc (a run of its own: tracing costs time and memory of its own): the bytes the cycle
  allocated and freed again (its peak above where it began) and the traced bytes it left behind, split
  by where they were allocated: the host (rig, firmware_protocol, ...) or the simulated rig (sim_backend),
  which in lockstep runs inside the host's write() and so inside its cycle.
The first --warmup cycles are left out (caches and free lists fill in the first cycles). The probe's own
reads allocate and free the same each cycle, so they cancel from every difference.
Prints the machine figure, then per core and mode the median and the sum over the cycles.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import machine
import numpy as np

from rig.experiment.row import columns
from rig.runlog.export import RECORD

ROOT = Path(__file__).resolve().parent.parent
PAGE = 4096


class Probe:
    """A publisher: one sample of each counter per on_row, into arrays allocated before the run."""

    def __init__(self, cycles: int, traced: bool) -> None:
        self.blocks = np.zeros(cycles + 1, dtype=np.int64)
        self.faults = np.zeros(cycles + 1, dtype=np.int64)
        self.peak = np.zeros(cycles + 1, dtype=np.int64)
        self.current = np.zeros(cycles + 1, dtype=np.int64)
        self.k = 0
        self.traced = traced
        self.warmup = 0
        self.snapshots: list[object] = []

    def on_row(self, values: object) -> None:
        k = self.k
        if k >= len(self.blocks):
            return
        self.faults[k] = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
        self.blocks[k] = sys.getallocatedblocks()
        if self.traced:
            import tracemalloc

            if k == self.warmup or k == len(self.blocks) - 1:  # outside the cycles measured: taken last
                self.snapshots.append(tracemalloc.take_snapshot())
            self.current[k], self.peak[k] = tracemalloc.get_traced_memory()
            tracemalloc.reset_peak()
        self.k = k + 1

    def close(self) -> None:
        pass


def child(mode: str, cycles: int, warmup: int) -> dict:
    from rig.experiment.runner import run_experiment
    from rig.loading import load_config
    from rig.realtime import RealtimeRecord

    cfg = load_config()
    probe = Probe(cycles, traced=mode == "traced")
    probe.warmup = warmup
    realtime = RealtimeRecord(None, None, True) if mode == "locked" else None
    if mode == "traced":
        import tracemalloc

        tracemalloc.start()
    with tempfile.TemporaryDirectory() as out:
        result = run_experiment(cfg, controller="fs1", out=out, duration=(cycles + 1) / cfg.timing.rate_hz,
                                publishers=[probe], realtime=realtime)
        if not result.stop.ok:
            raise SystemExit(f"the run stopped: {result.stop.line()}")
        record = result.folder / RECORD
        row_bytes = 8 * len(columns(cfg.n_joints)) + 8  # the values and the commit word
        head = record.stat().st_size - result.cycles * row_bytes
    n = min(probe.k, cycles + 1)
    s = slice(warmup, n)
    blocks, faults = np.diff(probe.blocks[s]), np.diff(probe.faults[s])
    # cycle j stores row j between on_row j-1 and on_row j: does that row reach into a page not written yet?
    rows = np.arange(warmup + 1, n)
    new_page = (head + (rows + 1) * row_bytes - 1) // PAGE > (head + rows * row_bytes - 1) // PAGE
    out = {"cycles": int(len(blocks)), "blocks_median": float(np.median(blocks)),
           "blocks_sum": int(blocks.sum()),
           "blocks_cycles_nonzero": int(np.count_nonzero(blocks)), "faults_median": float(np.median(faults)),
           "faults_sum": int(faults.sum()), "faults_record_pages": int(faults[new_page].sum()),
           "faults_other_cycles": int(np.count_nonzero(faults[~new_page]))}
    if mode == "traced":
        # peak[k] is the high-water mark between sample k-1 and k (reset at k-1), current[k-1] where it began
        transient = probe.peak[s][1:] - probe.current[s][:-1]
        left = np.diff(probe.current[s])
        out |= {"transient_bytes_median": float(np.median(transient)),
                "transient_bytes_max": int(transient.max()), "transient_max_at": int(np.argmax(transient)),
                "transient_over_16k": int(np.count_nonzero(transient > 16 << 10)),
                "left_bytes_sum": int(left.sum())}
        sim = host = 0
        for stat in probe.snapshots[-1].compare_to(probe.snapshots[0], "filename"):
            if f"{os.sep}sim_backend{os.sep}" in stat.traceback[0].filename:
                sim += stat.size_diff
            elif "tracemalloc" not in stat.traceback[0].filename:
                host += stat.size_diff
        out |= {"left_host_bytes": host, "left_sim_bytes": sim}
    if realtime is not None:
        out["locked_kib"] = realtime.locked_kib
    return out


def _run(core: str, mode: str, cycles: int, warmup: int) -> dict | str:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if core == "python":
        env["UARM_PURE_PYTHON"] = "1"
    else:
        env.pop("UARM_PURE_PYTHON", None)
    done = subprocess.run([sys.executable, __file__, "--child", mode, "--cycles", str(cycles), "--warmup",
                           str(warmup)], capture_output=True, text=True, env=env, timeout=600)
    if done.returncode != 0:
        return (done.stderr.strip().splitlines() or ["failed"])[-1]
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--child", choices=("plain", "locked", "traced"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.cycles, args.warmup)))
        return
    print(f"machine: {machine.line()}")
    print(f"FS1, lockstep, {args.cycles} cycles after activation, the first {args.warmup} left out; "
          "per cycle the median, over the cycles the sum")
    for core in ("compiled", "python"):
        for mode in ("plain", "locked", "traced"):
            r = _run(core, mode, args.cycles, args.warmup)
            if isinstance(r, str):
                print(f"{core:<9}{mode:<7} {r}")
                continue
            line = (f"{core:<9}{mode:<7} blocks {r['blocks_median']:+.0f}/cycle (sum {r['blocks_sum']:+d}, "
                    f"{r['blocks_cycles_nonzero']} cycles not 0); minor faults "
                    f"{r['faults_median']:.0f}/cycle (sum {r['faults_sum']}, {r['faults_record_pages']} on a "
                    f"new page of the record, the rest in {r['faults_other_cycles']} cycles)")
            if mode == "traced":
                line += (f"; transient {r['transient_bytes_median']:.0f} B/cycle (max "
                         f"{r['transient_bytes_max']} at cycle {r['transient_max_at'] + args.warmup + 1}, "
                         f"{r['transient_over_16k']} cycles over 16 KiB); left {r['left_bytes_sum']:+d} B: "
                         f"host {r['left_host_bytes']:+d}, simulated rig {r['left_sim_bytes']:+d}")
            print(line)

if __name__ == "__main__":
    main()

"""What a run costs outside its control loop: each piece of the set-up and of the end, and the whole run.

Run: .venv/bin/python bench/outside.py [--repeats N]

1. Pieces, in this process, after one real FS1 run (its record is the data): median ms of each, compiled
   text core beside the Python reference where there are two. Set-up: the run folder, the record file,
   meta.yaml, catalogue.dbc (the expansion cold, and cached as a second run in a process finds it), the
   garbage collection before activate. End: samples.csv, samples.mat, metrics.json, stop.json, and the
   in-memory rows made into a table. The bus trace line per frame (7 frames + one commit, as a cycle).
2. Inside real runs: each piece timed where the runner calls it, in the first run of a fresh process
   (what `rig run` pays: first calls, lazy imports, uncached catalogue and versions) and in its second.
3. Whole runs: wall time of run_experiment (folder included) per run, compiled cores and
   UARM_PURE_PYTHON=1 each in a process of its own; 4 s / wall = real-time factor (goal >= 10 / >= 4).
The figures depend on the machine's load: `timeit sum(range(1000))` and a one-call numpy probe are
printed beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import machine as figure
import numpy as np

from firmware_protocol import cores as registry
from rig.experiment.metrics import run_metrics
from rig.experiment.runner import _write_catalogue, cores, run_experiment
from rig.experiment.trace import BusTrace
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.runlog import RunFolder, StopReason
from rig.runlog.export import write_csv, write_mat
from rig.runlog.record import RecordWriter, read_record
from rig.transport.message import frame as message_frame


def machine() -> str:
    a, pc, ts = np.ones(3), time.perf_counter, []
    for _ in range(2000):
        t0 = pc()
        np.abs(a)
        ts.append(pc() - t0)
    return f"{figure.line()}; numpy probe {statistics.median(ts) * 1e6:.2f} µs"


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts) * 1e3


def pieces(repeats: int, tmp: Path) -> None:
    cfg = load_config()
    result = run_experiment(cfg, controller="fs1", out=tmp / "first")
    rec = read_record(result.folder / "samples.bin")
    names, data, units = rec.names, rec.data, [c.unit for c in rec.columns]
    rows = data.tolist()
    cfg = result_cfg = load_config()
    out = tmp / "pieces"
    n = iter(range(10**6))

    def folder() -> RunFolder:
        return RunFolder.create(out, f"p{next(n)}")

    f = folder()

    def record() -> None:
        RecordWriter(f.file("samples.bin"), rec.columns).close()

    def meta() -> None:
        f.write_meta(cfg, controller="fs1", backend="sim", seed=cfg.seed, pid=os.getpid(), cores=cores("sim"))

    def catalogue_cold() -> None:
        from firmware_protocol.expand import _expanded_dbc

        _expanded_dbc.cache_clear()
        _write_catalogue(cfg, f)

    def metrics() -> dict:
        return run_metrics(names, data, cfg.n_joints, {}, LineConstraint.from_config(cfg))

    m = metrics()
    kept = RecordWriter(f.file("kept.bin"), rec.columns)
    for row in rows:
        kept.append(row)
    kept.close()
    stop = StopReason(True, "completed", cycle=len(data) - 1, t=float(data[-1, 0]))
    rows_set = [
        ("set-up: RunFolder.create", lambda: folder(), None),
        ("set-up: samples.bin opened (RecordWriter)", record, None),
        ("set-up: meta.yaml (one write)", meta, None),
        ("set-up: catalogue.dbc, expansion cold", catalogue_cold, None),
        ("set-up: catalogue.dbc, cached", lambda: _write_catalogue(cfg, f), None),
        ("end: table from lists of floats (before)", lambda: np.array(rows, dtype=float), None),
        ("end: table from the record's rows (now)", kept.table, None),
        ("end: table read back from samples.bin", lambda: read_record(result.folder / "samples.bin"), None),
        ("end: samples.csv", lambda: write_csv(f.file("c.csv"), names, data, core="compiled"),
         lambda: write_csv(f.file("p.csv"), names, data, core="python")),
        ("end: samples.mat", lambda: write_mat(f.file("samples.mat"), names, data, units), None),
        ("end: metrics computed", metrics, None),
        ("end: metrics.json written", lambda: f.write_metrics(m), None),
        ("end: stop.json written", lambda: f.write_stop(stop), None),
    ]
    del result_cfg
    print(f"\npieces outside the loop, median of {repeats}, ms ({machine()})")
    print(f"{'piece':48s} {'compiled':>9s} {'python':>9s}")
    for label, fn, ref in rows_set:
        c = median_ms(fn, repeats)
        p = f"{median_ms(ref, repeats):9.2f}" if ref is not None else f"{'':>9s}"
        print(f"{label:48s} {c:9.2f} {p}")
    same = f.file("c.csv").read_bytes() == f.file("p.csv").read_bytes()
    print(f"samples.csv compiled == python: {same}")
    trace_per_frame(tmp)


def trace_per_frame(tmp: Path) -> None:
    frames = [message_frame(0x181 + i % 5, bytes(range(8)), timestamp=1.79e9 + i * 1e-4,
                                     channel="uarm-sim", is_rx=i > 0) for i in range(7)]
    traces = {core: BusTrace(tmp / f"{core}.log", core=core) for core in ("compiled", "python")}
    calls: dict[str, list[float]] = {k: [] for k in traces}
    commits: dict[str, list[float]] = {k: [] for k in traces}
    pc = time.perf_counter
    for _ in range(3000):  # interleaved: both see the same load
        for core, trace in traces.items():
            t0 = pc()
            for msg in frames:
                trace(msg)
            t1 = pc()
            trace.commit()
            commits[core].append(pc() - t1)
            calls[core].append((t1 - t0) / len(frames))
    for trace in traces.values():
        trace.close()
    same = (tmp / "compiled.log").read_bytes() == (tmp / "python.log").read_bytes()
    c, p = (statistics.median(calls[k]) * 1e6 for k in ("compiled", "python"))
    cc, cp = (statistics.median(commits[k]) * 1e6 for k in ("compiled", "python"))
    print(f"bus trace, median µs: a frame's line {c:.2f} compiled, {p:.2f} python ({p / c:.1f}x); "
          f"a cycle's commit {cc:.2f} / {cp:.2f}; same bytes: {same}")


_CHILD = """
import gc, json, sys, tempfile, time
real, collects = gc.collect, []
def timed(*generation):  # the runner's collection before activate, timed (argv[2] "full": as it was)
    t0 = time.perf_counter()
    real() if sys.argv[2] == "full" else real(*generation)
    collects.append(time.perf_counter() - t0)
gc.collect = timed
from rig.experiment.runner import run_experiment
from rig.loading import load_config
cfg = load_config()
walls = []
with tempfile.TemporaryDirectory() as tmp:
    for _ in range(int(sys.argv[1])):
        t0 = time.perf_counter()
        assert run_experiment(cfg, controller="fs1", out=tmp).stop.ok
        walls.append(time.perf_counter() - t0)
print(json.dumps([walls, collects]))
"""


def whole(repeats: int) -> None:
    print(f"\nwhole FS1 run (run_experiment, folder included), wall s; the first run of a process beside the "
          f"median of the next {repeats} ({machine()})")
    print(f"{'cores, collection before activate':36s} {'first':>7s} {'median':>7s} {'real time x':>12s} "
          f"{'collect ms':>10s}")
    for label, env in (("compiled", {}), ("fallback", {"UARM_PURE_PYTHON": "1"})):
        for gen in ("as run", "full"):
            out = subprocess.run([sys.executable, "-c", _CHILD, str(repeats + 1), gen], capture_output=True,
                                 text=True, env={**os.environ, **env}, timeout=600, check=True)
            walls, collects = json.loads(out.stdout.strip().splitlines()[-1])
            med = statistics.median(walls[1:])
            print(f"{label + ', ' + gen:36s} {walls[0]:7.3f} {med:7.3f} {4.0 / med:12.2f} "
                  f"{statistics.median(collects) * 1e3:10.1f}")
    print("goals: <= 0.4 s compiled (10x real time), <= 1 s with the Python fallback")


_INSIDE = """
import json, sys, tempfile, time
import rig.experiment.runner as R
import rig.experiment.backend as B
from rig.hal import Rig
from rig.runlog import RunFolder
import rig.runlog.export as E
import rig.experiment.metrics as M
pc, spent = time.perf_counter, {}
def timed(owner, attr, key):
    fn = getattr(owner, attr)
    def wrapper(*a, **k):
        t0 = pc()
        try:
            return fn(*a, **k)
        finally:
            spent[key] = spent.get(key, 0.0) + pc() - t0
    setattr(owner, attr, wrapper)
for owner, attr, key in [
        (RunFolder, "create", "set-up: run folder"), (R._Loop, "_write_meta", "set-up: meta.yaml"),
        (R, "_write_catalogue", "set-up: catalogue.dbc"),
        (Rig, "configure", "set-up: configure"), (R.gc, "collect", "set-up: gc before activate"),
        (Rig, "activate", "set-up: activate"), (R._Loop, "close", "end: record and publishers closed"),
        (R, "write_csv", "end: samples.csv"), (R, "write_mat", "end: samples.mat"),
        (R, "run_metrics", "end: metrics computed"), (RunFolder, "write_metrics", "end: metrics.json"),
        (RunFolder, "write_stop", "end: stop.json"), (R._Loop, "finish", "end: finish() in all"),
        (R._Loop, "run", "run(): set-up + loop")]:
    timed(owner, attr, key)
from rig.loading import load_config
cfg = load_config()
out = []
with tempfile.TemporaryDirectory() as tmp:
    for _ in range(2):
        spent.clear()
        t0 = pc()
        assert R.run_experiment(cfg, controller="fs1", out=tmp).stop.ok
        spent["whole run_experiment"] = pc() - t0
        out.append(dict(spent))
print(json.dumps(out))
"""


def inside() -> None:
    print(f"\ninside real FS1 runs: ms per piece where the runner calls it; the first run of a fresh process "
          f"and its second ({machine()})")
    got = {}
    for label, env in (("compiled", {}), ("fallback", {"UARM_PURE_PYTHON": "1"})):
        out = subprocess.run([sys.executable, "-c", _INSIDE], capture_output=True, text=True,
                             env={**os.environ, **env}, timeout=600, check=True)
        got[label] = json.loads(out.stdout.strip().splitlines()[-1])
    keys = list(got["compiled"][0])
    print(f"{'piece':36s} {'compiled 1st':>12s} {'2nd':>8s} {'fallback 1st':>12s} {'2nd':>8s}")
    for key in keys:
        c, f = got["compiled"], got["fallback"]
        print(f"{key:36s} {c[0][key] * 1e3:12.1f} {c[1][key] * 1e3:8.1f} {f[0][key] * 1e3:12.1f} "
              f"{f[1][key] * 1e3:8.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"text core: {registry.automatic('text')}")
    with tempfile.TemporaryDirectory() as tmp:
        pieces(args.repeats, Path(tmp))
    inside()
    whole(args.repeats)


if __name__ == "__main__":
    main()

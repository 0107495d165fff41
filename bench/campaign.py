"""Campaign throughput on Dask: runs per minute with 1 and 2 workers, overhead per task, a 5 x 40 campaign.

Run: .venv/bin/python bench/campaign.py [--duration S] [--runs N] [--plants N] [--skip-campaign]

1. Bare run: run_experiment in this process, the same run a task makes (median of --repeats).
2. Runs per minute: N tasks of the same run on a LocalCluster of 1, then 2 workers (one thread each), the
   cluster started before the clock starts; results written to a campaign SQLite as they complete, as
   rig sweep does. Scaling = rate(2) / rate(1); the machine has 2 cores, so 2 is the ceiling.
3. Overhead per task = (wall of the 1-worker batch / N) - the bare run: config build on the worker, Dask's
   scheduling and transfer, the store's write.
4. A 5 controllers x --plants plants campaign (configs/campaigns/table4-plants.yaml, runs of --duration s),
   start to summary, with the default LocalCluster of 2 workers.
The figures depend on the machine's load (other processes share the cores): a timeit probe is printed
beside them, and `uptime`'s load average before and after.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import tempfile
import time
from pathlib import Path

import machine

ROOT = Path(__file__).resolve().parents[1]


def spec_text(duration: float, runs: int) -> str:
    from rig.config import DEFAULT_CONFIG

    return (f"name: bench\nbase: {DEFAULT_CONFIG}\ncontrollers: [fs1]\nduration: {duration}\n"
            f"vary:\n  seed: {{range: [0, {runs}]}}\n")


def bare_run(duration: float, repeats: int) -> float:
    from rig.experiment.runner import run_experiment
    from rig.loading import load_config

    cfg = load_config()
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            t0 = time.perf_counter()
            run_experiment(cfg, controller="fs1", out=Path(tmp) / f"r{i}", exact_out=True, seed=i,
                           duration=duration)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def batch(workers: int, duration: float, runs: int) -> float:
    """Wall seconds of `runs` tasks on a started LocalCluster of `workers`, stored as they complete."""
    from rig.campaign import executor
    from rig.campaign.spec import plan_from_text
    from rig.campaign.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        plan = plan_from_text(spec_text(duration, runs), "bench.yaml", Path(tmp))
        store = Store.create(Path(tmp), plan)
        tasks = [executor.Task(r.run_id, r.controller, r.values, plan.base, plan.duration, None)
                 for r in store.todo()]
        with executor.connect(workers) as client:
            client.wait_for_workers(workers, timeout=120)
            for module in ("rig.experiment.runner", "sim_backend.attach.virtual", "rig.control"):
                client.run(importlib.import_module, module)  # every worker warm: imports are not runs
            t0 = time.perf_counter()
            executor.execute(client, tasks, lambda rid, res: store.record(rid, res),
                             lambda rid, msg: store.record_error(rid, msg), stall_timeout_s=600)
            wall = time.perf_counter() - t0
        done = store.counts()["done"]
        store.close()
        if done != runs:
            raise SystemExit(f"only {done} of {runs} runs completed")
    return wall


def campaign(duration: float, plants: int) -> tuple[float, int]:
    import yaml

    from rig.campaign import sweep
    from rig.campaign.spec import plan_from_text
    from rig.campaign.summary import summarize

    path = ROOT / "configs" / "campaigns" / "table4-plants.yaml"
    data = yaml.safe_load(path.read_text())
    data["duration"] = duration
    data["lhs"]["samples"] = plants
    data["base"] = str(ROOT / "configs" / "uarm.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        plan = plan_from_text(yaml.safe_dump(data), str(path), path.parent)
        folder = sweep.start(plan, Path(tmp))
        out = sweep.run(folder, workers=2, progress=False)
        summarize(folder)
        return time.perf_counter() - t0, out.counts["done"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0, help="seconds of experiment per run (default 1.0)")
    ap.add_argument("--runs", type=int, default=12, help="runs per throughput batch (default 12)")
    ap.add_argument("--repeats", type=int, default=3, help="bare runs for the median (default 3)")
    ap.add_argument("--plants", type=int, default=40, help="plants of the 5-controller campaign (default 40)")
    ap.add_argument("--skip-campaign", action="store_true", help="only the throughput figures")
    args = ap.parse_args()

    print(f"bench/campaign.py: runs of {args.duration:g} s of the experiment ({machine.line()})")
    bare = bare_run(args.duration, args.repeats)
    print(f"bare run_experiment, this process (median of {args.repeats}): {bare:.3f} s "
          f"= {60 / bare:.1f} runs/min")
    walls = {}
    for w in (1, 2):
        walls[w] = batch(w, args.duration, args.runs)
        print(f"{w} worker{'s' if w > 1 else ' '}: {args.runs} runs in {walls[w]:.2f} s = "
              f"{60 * args.runs / walls[w]:.1f} runs/min")
    print(f"scaling 2 workers / 1 worker: {walls[1] / walls[2]:.2f}x (ceiling 2 on 2 cores)")
    per_task = walls[1] / args.runs
    print(f"per task on 1 worker: {per_task:.3f} s; overhead over the bare run: {per_task - bare:+.3f} s "
          f"({100 * (per_task - bare) / bare:+.1f} %)")
    if not args.skip_campaign:
        wall, done = campaign(args.duration, args.plants)
        print(f"campaign 5 controllers x {args.plants} plants ({done} runs of {args.duration:g} s), "
              f"2 workers, start to summary: {wall:.1f} s = {wall / 60:.1f} min")
    print(f"({machine.line()})")


if __name__ == "__main__":  # the local cluster's workers are spawned processes: they must not re-run this
    main()

"""A sweep from start to summary: the campaign folder, the store, the runs on Dask, the report."""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass
from pathlib import Path

from . import executor
from .progress import CampaignProgress
from .spec import Plan
from .store import Store

RUNS_DIR = "runs"  # run folders with --keep-folders


@dataclass(frozen=True)
class Outcome:
    folder: Path
    recorded: int  # results written in this session
    duplicates: int  # results that arrived for a run already done (ignored)
    counts: dict[str, int]


def new_folder(out: Path, plan: Plan) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    folder = out / f"{stamp}-{plan.name}"
    n = 1
    while folder.exists():
        n += 1
        folder = out / f"{stamp}-{plan.name}-{n}"
    folder.mkdir(parents=True)
    (folder / "spec.yaml").write_text(plan.text, encoding="utf-8")
    return folder


def start(plan: Plan, out: Path) -> Path:
    """Make the campaign folder and its database with every run pending; nothing runs yet."""
    folder = new_folder(out, plan)
    Store.create(folder, plan).close()
    return folder


def run(folder: Path, *, workers: int | None = None, scheduler: str | None = None,
        keep_folders: bool = False, progress: bool = True) -> Outcome:
    """Run whatever has no result yet in the campaign at folder (all of it, the first time)."""
    store = Store.open(folder)
    try:
        base = store.meta_json("base")
        duration = store.meta_json("duration")
        stall = store.meta_json("stall_timeout_s")
        todo = store.todo()
        counts = store.counts()
        keep_dir = None
        if keep_folders:
            keep_dir = str((folder / RUNS_DIR).resolve())
            Path(keep_dir).mkdir(exist_ok=True)
        tasks = [executor.Task(r.run_id, r.controller, r.values, base, duration, keep_dir) for r in todo]
        total = sum(counts[k] for k in ("pending", "done", "error"))
        bar = CampaignProgress(total, done=counts["done"], failed=counts["stopped"], enabled=progress)
        tally = {"recorded": 0, "duplicates": 0}

        def on_result(run_id: str, result: dict) -> None:
            if store.record(run_id, result):
                tally["recorded"] += 1
                bar.update(failed=not result["ok"])
            else:
                tally["duplicates"] += 1

        def on_failure(run_id: str, message: str) -> None:
            if store.record_error(run_id, message):
                bar.update(failed=True)

        try:
            if tasks:
                with executor.connect(workers, scheduler) as client:
                    executor.execute(client, tasks, on_result, on_failure, stall)
        finally:
            bar.close()
        return Outcome(folder, tally["recorded"], tally["duplicates"], store.counts())
    finally:
        store.close()


def describe(folder: Path) -> str:
    store = Store.open(folder)
    try:
        c = store.counts()
        params = json.loads(store.meta("parameters"))
        return (f"campaign {store.meta('name')}: {c['done']} runs done ({c['stopped']} stopped by a check), "
                f"{c['error']} failed, {c['pending']} pending; varied: {', '.join(params) or 'nothing'}")
    finally:
        store.close()

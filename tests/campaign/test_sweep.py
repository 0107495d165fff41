"""Sweeps on real Dask clusters: local, external processes, a worker killed, the campaign killed."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
from pathlib import Path

import pytest

from rig.campaign import sweep
from rig.campaign.spec import plan_from_text
from rig.campaign.store import Store

from .conftest import BIN, SMALL_RUNS, SMALL_SPEC, results, stop_process, wait_for

pytest.importorskip("distributed")


def done_count(folder: Path) -> int:
    store = Store.open(folder)
    try:
        return store.counts()["done"]
    finally:
        store.close()


def test_local_cluster_runs_every_run_once_with_its_indices(reference: Path) -> None:
    rows = results(reference)
    assert len(rows) == SMALL_RUNS
    assert {r[5] for r in rows} == {"done"}
    for r in rows:
        assert r[6] == 1, r[7]  # completed, not stopped by a check
        assert r[8] == 301  # 0.3 s at 1 kHz, both ends
        assert all(math.isfinite(v) and v > 0 for v in r[9:12])
    # Every controller ran every scenario, on the same values.
    by_scenario: dict[int, set] = {}
    for r in rows:
        by_scenario.setdefault(r[1], set()).add((r[3], r[4]))
    assert len(by_scenario) == 4 and all(len(v) == 1 for v in by_scenario.values())
    # The varied friction reaches the plant: the same controller and seed with another friction differs.
    nom = sorted((r for r in rows if r[2] == "nom" and r[3] == 0), key=lambda r: r[4])
    assert nom[0][10] != nom[1][10]


def test_external_scheduler_and_workers_give_identical_results(reference: Path, tmp_path: Path,
                                                               external_cluster) -> None:
    cluster = external_cluster(2)
    plan = plan_from_text(SMALL_SPEC, "small.yaml", tmp_path)
    folder = sweep.start(plan, tmp_path / "ext")
    out = sweep.run(folder, scheduler=cluster.address, progress=False)
    assert out.recorded == SMALL_RUNS and out.counts["done"] == SMALL_RUNS
    assert results(folder) == results(reference)  # bit for bit: lockstep runs do not depend on the worker


def test_a_worker_killed_mid_campaign_costs_nothing(reference: Path, tmp_path: Path,
                                                    external_cluster) -> None:
    cluster = external_cluster(2)
    plan = plan_from_text(SMALL_SPEC, "small.yaml", tmp_path)
    folder = sweep.start(plan, tmp_path / "kill-worker")
    outcome: dict = {}
    thread = threading.Thread(target=lambda: outcome.update(
        out=sweep.run(folder, scheduler=cluster.address, progress=False)), daemon=True)
    thread.start()
    wait_for(lambda: done_count(folder) >= 1, 120, "the first result")
    victim = cluster.workers[0]
    os.kill(victim.pid, signal.SIGKILL)  # mid-run: runs take turns back to back on both workers
    victim.wait(timeout=10)
    thread.join(timeout=240)
    assert not thread.is_alive(), "the campaign did not finish after a worker died"
    assert outcome["out"].counts["done"] == SMALL_RUNS
    assert outcome["out"].recorded == SMALL_RUNS  # each run counted once
    assert results(folder) == results(reference)


def test_campaign_process_killed_then_resume_completes_the_rest(reference: Path, tmp_path: Path,
                                                                 write_spec) -> None:
    spec = write_spec(SMALL_SPEC)
    out_dir = tmp_path / "campaigns"
    proc = subprocess.Popen([str(BIN / "rig"), "sweep", str(spec), "--workers", "1", "--out", str(out_dir),
                             "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        wait_for(lambda: any(out_dir.glob("*/campaign.sqlite")), 60, "the campaign folder")
        folder = next(out_dir.glob("*/campaign.sqlite")).parent
        wait_for(lambda: done_count(folder) >= 2, 120, "two results")
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its local cluster, at once
        proc.wait(timeout=10)
    finally:
        stop_process(proc)
    before = done_count(folder)
    assert 2 <= before < SMALL_RUNS, f"{before} of {SMALL_RUNS} done when killed: kill it earlier"
    out = sweep.run(folder, workers=2, progress=False)
    assert out.recorded == SMALL_RUNS - before  # only what was missing ran
    assert out.counts["done"] == SMALL_RUNS
    assert results(folder) == results(reference)


def test_keep_folders_keeps_each_run_folder(tmp_path: Path) -> None:
    text = SMALL_SPEC.replace("seed: [0, 1]", "seed: [0]").replace("samples: 2", "samples: 1")
    plan = plan_from_text(text, "small.yaml", tmp_path)
    folder = sweep.start(plan, tmp_path)
    sweep.run(folder, workers=1, keep_folders=True, progress=False)
    kept = sorted(p.name for p in (folder / "runs").iterdir())
    assert kept == [r.run_id for r in plan.runs]
    assert all((folder / "runs" / k / "samples.csv").is_file() for k in kept)


def test_cli_sweep_prints_the_summary_and_writes_csv_and_pngs(write_spec, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    text = SMALL_SPEC.replace("seed: [0, 1]", "seed: [0]")
    proc = subprocess.run([str(BIN / "rig"), "sweep", str(write_spec(text)), "--workers", "2",
                           "--out", str(tmp_path / "c"), "--no-progress"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    folder = next((tmp_path / "c").iterdir())
    assert "P(ranks first)" in proc.stdout and "median [95 % interval]" in proc.stdout
    lines = (folder / "runs.csv").read_text().splitlines()
    assert len(lines) == 1 + 4 and lines[0].startswith("run_id,scenario,controller,seed,")
    for png in ("boxplots.png", "ranking.png"):
        assert (folder / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_scheduler_without_workers_stops_the_campaign_at_the_stall_timeout(tmp_path: Path,
                                                                             external_cluster) -> None:
    from rig.campaign.executor import ClusterError

    cluster = external_cluster(0)
    plan = plan_from_text(SMALL_SPEC.replace("stall_timeout_s: 120", "stall_timeout_s: 3"), "small.yaml",
                          tmp_path)
    folder = sweep.start(plan, tmp_path / "idle")
    with pytest.raises(ClusterError, match="no run finished within 3 s .8 waiting.: does the scheduler"):
        sweep.run(folder, scheduler=cluster.address, progress=False)
    assert Store.open(folder).counts()["pending"] == SMALL_RUNS  # nothing lost: --resume runs them all

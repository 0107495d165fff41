"""Fixtures for campaigns: a small spec, real Dask clusters on 127.0.0.1, each closed after use."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from rig.config import DEFAULT_CONFIG

BIN = Path(sys.executable).parent

# 2 controllers x 2 seeds x 2 sampled plants = 8 runs of 0.3 s of the experiment (300 cycles at 1 kHz).
SMALL_SPEC = f"""
name: small
base: {DEFAULT_CONFIG}
controllers: [nom, fs1]
duration: 0.3
stall_timeout_s: 120
vary:
  seed: [0, 1]
  plant.viscous_friction[0]: {{uniform: [0.005, 0.03]}}
lhs: {{samples: 2, seed: 7}}
"""
SMALL_RUNS = 8
# Columns that are the same whichever worker ran the run (wall time, worker and versions are not).
RESULT_KEYS = ("run_id", "scenario", "controller", "seed", "plant.viscous_friction[0]", "status", "ok",
               "stop", "cycles", "L2_rad", "E_tau_Nms", "E_lambda", "E_lambda_1", "E_lambda_2",
               "torque_clamps")


def results(folder: Path) -> list[tuple]:
    from rig.campaign.store import Store

    store = Store.open(folder)
    try:
        return [tuple(r[k] for k in RESULT_KEYS) for r in store.rows("1")]
    finally:
        store.close()


@pytest.fixture
def write_spec(tmp_path: Path) -> Callable[[str], Path]:
    def write(text: str, name: str = "spec.yaml") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p

    return write


def wait_for(predicate: Callable[[], bool], timeout_s: float, what: str, poll_s: float = 0.1) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def stop_process(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """End a process we started (its whole session, so its children too), at most timeout_s."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=timeout_s)
    else:
        try:  # the leader is gone; children left in its session go too
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


class ExternalCluster:
    """`dask scheduler` and `dask worker` as separate processes on 127.0.0.1."""

    def __init__(self, tmp: Path, workers: int) -> None:
        self.tmp = tmp
        self.file = tmp / "scheduler.json"
        self.scheduler = subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--dashboard-address", "127.0.0.1:0",
             "--scheduler-file", str(self.file)],
            stdout=subprocess.DEVNULL, stderr=open(tmp / "scheduler.log", "wb"), start_new_session=True)
        self.workers: list[subprocess.Popen] = []
        try:
            wait_for(lambda: self.file.is_file() and self.file.stat().st_size > 0, 60, "the scheduler file")
            wait_for(lambda: "address" in self._info(), 10, "the scheduler address")
            self.address = self._info()["address"]
            for i in range(workers):
                self.add_worker(i)
            if workers:
                self.wait_workers(workers)
        except BaseException:
            self.close()
            raise

    def _info(self) -> dict:
        try:
            return json.loads(self.file.read_text())
        except (OSError, ValueError):
            return {}

    def add_worker(self, i: int) -> subprocess.Popen:
        # No nanny: a killed worker stays dead, so the campaign must finish on the others.
        p = subprocess.Popen(
            [str(BIN / "dask"), "worker", self.address, "--nthreads", "1", "--no-nanny",
             "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "60", "--name", f"w{i}"],
            stdout=subprocess.DEVNULL, stderr=open(self.tmp / f"worker{i}.log", "wb"), start_new_session=True)
        self.workers.append(p)
        return p

    def wait_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(n, timeout=90)

    def close(self) -> None:
        for p in self.workers:
            stop_process(p)
        stop_process(self.scheduler)


@pytest.fixture
def external_cluster(tmp_path: Path) -> Iterator[Callable[[int], ExternalCluster]]:
    made: list[ExternalCluster] = []

    def make(workers: int) -> ExternalCluster:
        c = ExternalCluster(tmp_path, workers)
        made.append(c)
        return c

    yield make
    for c in made:
        c.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small sweep on the default LocalCluster of 2 workers: the results the other ways must match."""
    from rig.campaign import sweep
    from rig.campaign.spec import plan_from_text

    tmp = tmp_path_factory.mktemp("reference")
    plan = plan_from_text(SMALL_SPEC, "small.yaml", tmp)
    folder = sweep.start(plan, tmp)
    sweep.run(folder, workers=2, progress=False)
    return folder

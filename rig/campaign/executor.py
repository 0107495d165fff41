"""Runs on Dask: a local cluster or an existing scheduler, and nothing else differs between the two.

One task is one run: the worker builds the run's config from the base mapping and the varied values and
calls the same `run_experiment` as `rig run`, in lockstep on the simulated rig. The task is a plain
module-level function, so a `dask worker` started anywhere with this package installed can run it.
"""

from __future__ import annotations

import contextlib
import functools
import os
import platform
import shutil
import socket
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from rig.errors import RigError

from .spec import config_mapping

# An uncaught error in a task, or a task whose workers kept dying (Dask's KilledWorker).
TaskFailure = tuple[str, str]


class ClusterError(RigError):
    """No cluster to run on, or one that stopped answering."""


@dataclass(frozen=True)
class Task:
    """What a worker needs for one run; small, so it travels with the task."""

    run_id: str
    controller: str
    values: dict[str, Any]
    base: dict
    duration: float | None
    keep_dir: str | None  # the campaign's runs/ folder with --keep-folders, else None


@functools.cache
def worker_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("uarm-rig", "numpy", "scipy", "pydantic", "python-can", "distributed"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def run_task(task: Task) -> dict[str, Any]:
    """Run one experiment on this worker and return its result row (indices, stop, wall time)."""
    from rig.experiment.runner import run_experiment
    from rig.loading import config_from_dict

    mapping = config_mapping(task.base, task.values, task.controller)
    # A virtual CAN channel is shared by everything in one process: one per run keeps two runs that share a
    # multi-threaded worker apart.
    mapping["bus"]["can"]["channel"] = f"campaign-{os.getpid()}-{task.run_id}"
    cfg = config_from_dict(mapping, f"run {task.run_id}")
    tmp = None
    if task.keep_dir is not None:
        out, exact = Path(task.keep_dir) / task.run_id, True
        if out.exists():  # a retry after a lost worker: the folder of the attempt that died goes
            shutil.rmtree(out)
    else:
        tmp = tempfile.mkdtemp(prefix=f"rig-campaign-{task.run_id}-")
        out, exact = Path(tmp) / task.run_id, True
    start = time.perf_counter()
    try:
        result = run_experiment(cfg, controller=task.controller, backend="sim", out=out, exact_out=exact,
                                duration=task.duration)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    wall = time.perf_counter() - start
    m = result.metrics
    return {
        "ok": int(result.stop.ok), "stop": result.stop.line(), "cycles": result.cycles,
        **{k: m.get(k) for k in ("L2_rad", "E_tau_Nms", "E_lambda", "E_lambda_1", "E_lambda_2",
                                 "torque_clamps")},
        "wall_s": wall, "worker": f"{socket.gethostname()}:{os.getpid()}", "versions": worker_versions(),
    }


@contextlib.contextmanager
def connect(workers: int | None = None, scheduler: str | None = None,
            timeout_s: float = 30.0) -> Iterator[Any]:
    """A dask.distributed Client: on `scheduler` if given, else on a new LocalCluster of `workers`."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ClusterError("campaigns need dask.distributed: pip install '.[campaign]'") from None
    import logging

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    # One thread per worker: a run is pure Python and holds the GIL, so threads would only take turns.
    # Loopback only. The scheduler serves HTTP (health, metrics) whatever dashboard_address says: port 0
    # gives it a free port instead of fighting another cluster for 8787.
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    try:
        client = Client(cluster, timeout=f"{timeout_s}s")
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def execute(client: Any, tasks: list[Task], on_result: Callable[[str, dict], None],
            on_failure: Callable[[str, str], None], stall_timeout_s: float) -> None:
    """Submit every task and hand each result over the moment it completes.

    A worker lost mid-run costs that run a restart elsewhere (the scheduler re-queues it). If nothing
    completes within stall_timeout_s the campaign stops with a ClusterError (a scheduler without workers).
    """
    from distributed import wait
    from distributed.client import FIRST_COMPLETED

    stamp = f"{os.getpid()}-{time.time_ns()}"  # keys unique to this session: a resume never meets old ones
    futures = {client.submit(run_task, t, key=f"rig-run-{t.run_id}-{stamp}", pure=False): t.run_id
               for t in tasks}
    pending = set(futures)
    try:
        while pending:
            try:
                done, pending = wait(pending, timeout=stall_timeout_s, return_when=FIRST_COMPLETED)
            except TimeoutError:
                raise ClusterError(
                    f"no run finished within {stall_timeout_s:g} s ({len(pending)} waiting): does the "
                    "scheduler have workers? (stall_timeout_s in the spec sets this limit)") from None
            for fut in done:
                run_id = futures[fut]
                if fut.status == "finished":
                    on_result(run_id, fut.result())
                else:
                    exc = fut.exception()
                    on_failure(run_id, f"{type(exc).__name__}: {exc}")
                fut.release()
    finally:
        for fut in pending:
            fut.cancel()

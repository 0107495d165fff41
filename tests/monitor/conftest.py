"""Run folders for the monitor tests: written by real simulated runs, then replayed as if still growing.

OLD_RECORD drops the columns a record from before the drive flags and heartbeat ages lacks.

The runner's own samples.bin may not exist yet (older main), so the replay writes the record itself with
RecordWriter from the run's samples.csv, row by row, and releases bus.log up to the matching SYNC: what
a monitor attached mid-run would find on disk at that cycle.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from rig.experiment.runner import run_experiment
from rig.loading import load_config, with_faults
from rig.runlog import RunFolder, read_samples
from rig.runlog.record import Column, RecordWriter

OLD_RECORD = ("drive_", "heartbeat_age", "bus_errors", "lambda_true", "late_us")
DURATION = 0.3  # s: 301 cycles at 1 kHz, enough for a fault at 0.1 s to trip


class Replay:
    """A copy of a finished run folder that grows on demand: upto(k) makes cycles 0..k-1 visible."""

    def __init__(self, run: Path, dest: Path, extra: dict[str, np.ndarray] | None = None,
                 drop: tuple[str, ...] = ()) -> None:
        self.run = run
        self.path = dest
        dest.mkdir()
        for name in (RunFolder.META, RunFolder.CATALOGUE):
            shutil.copy(run / name, dest / name)
        cols = read_samples(run / RunFolder.SAMPLES)
        cols = {k: v for k, v in cols.items() if not k.startswith(drop)} if drop else cols
        cols.update(extra or {})
        self.names = list(cols)
        self.data = np.column_stack([cols[n] for n in self.names])
        self.writer = RecordWriter(dest / "samples.bin", [Column(n, "") for n in self.names])
        self.bus_lines = (run / RunFolder.TRACE).read_text().splitlines(keepends=True)
        self._bus = open(dest / RunFolder.TRACE, "w")  # noqa: SIM115 - closed in close()
        self._bus_at = 0
        self.syncs = [i for i, line in enumerate(self.bus_lines) if " 080#" in line]
        self.rows = 0

    def upto(self, k: int) -> None:
        for row in self.data[self.rows:k]:
            self.writer.append(row.tolist())
        self.rows = max(self.rows, k)
        end = self.syncs[k] if k < len(self.syncs) else len(self.bus_lines)  # before cycle k's SYNC
        if end > self._bus_at:
            self._bus.writelines(self.bus_lines[self._bus_at:end])
            self._bus.flush()
            self._bus_at = end

    def finish(self) -> None:
        """The rest of the rows and trace, then stop.json: the run has ended."""
        self.upto(len(self.data))
        self._bus.writelines(self.bus_lines[self._bus_at:])
        self._bus.flush()
        self._bus_at = len(self.bus_lines)
        shutil.copy(self.run / RunFolder.STOP, self.path / RunFolder.STOP)

    def close(self) -> None:
        self.writer.close()
        self._bus.close()


def _run(tmp_path_factory, name: str, faults: list[str]) -> Path:
    out = tmp_path_factory.mktemp(name) / "run"
    cfg = with_faults(load_config(), faults) if faults else load_config()
    run_experiment(cfg, out=out, exact_out=True, duration=DURATION)
    return out


@pytest.fixture(scope="session")
def clean_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory, "clean", [])


@pytest.fixture(scope="session")
def fault_run(tmp_path_factory) -> Path:
    """joint2's drive faults at 0.1 s: the FAULT frame trips node_fault at cycle 99."""
    return _run(tmp_path_factory, "fault", ["drive_fault:node=joint2,after=0.1"])


@pytest.fixture
def replay(tmp_path):
    made: list[Replay] = []

    def make(run: Path, extra: dict[str, np.ndarray] | None = None, drop: tuple[str, ...] = ()) -> Replay:
        r = Replay(run, tmp_path / f"replay{len(made)}", extra, drop)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()

"""A run folder read while it grows: the sample record, bus.log, meta.yaml and, at the end, stop.json.

Every read is a poll that never blocks and never holds a file open between polls, so the run cannot tell
it is watched: the record is followed with RecordFollower (complete, committed rows only), bus.log by
its complete lines. A folder written before the binary record existed is followed through samples.csv.
"""

from __future__ import annotations

import io
import json
import os
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import can
import numpy as np
import yaml

from rig.errors import RigError
from rig.runlog import RunFolder
from rig.runlog.record import RecordError, RecordFollower

from .busstats import BusStats
from .fields import Fields
from .limits import Limits, limits_from_config

RECORD = "samples.bin"
READ_CHUNK = 4 << 20  # bytes of bus.log taken per poll at most: a slow screen never stalls on a backlog


def newest_run(base: str | Path = "runs") -> Path:
    """The most recently modified run folder under base (one holding a meta.yaml)."""
    base = Path(base)
    runs = [p for p in base.glob("*/") if (p / RunFolder.META).is_file()] if base.is_dir() else []
    if not runs:
        raise RigError(f"no run folder under {base}/ (a folder with a {RunFolder.META}); name one: "
                       "rig monitor RUN_DIR")
    return max(runs, key=lambda p: (p / RunFolder.META).stat().st_mtime)


class _CsvFollower:
    """samples.csv's complete lines since the last poll (a run from before samples.bin)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.names: tuple[str, ...] | None = None
        self._offset = 0

    def poll(self) -> np.ndarray:
        try:
            with open(self.path, "rb") as f:
                f.seek(self._offset)
                raw = f.read()
        except FileNotFoundError:
            return np.empty((0, 0))
        end = raw.rfind(b"\n") + 1
        if end == 0:
            return np.empty((0, len(self.names or ())))
        self._offset += end
        lines = raw[:end].decode("utf-8").splitlines()
        if self.names is None:
            self.names = tuple(lines.pop(0).split(","))
        rows = [[float(v) for v in line.split(",")] for line in lines if line]
        return np.array(rows, dtype=float).reshape(len(rows), len(self.names))


class _BusLogTail:
    """Complete new lines of bus.log, parsed by python-can's candump -L reader, fed to BusStats."""

    def __init__(self, path: Path, stats: BusStats) -> None:
        self.path = path
        self.stats = stats
        self._offset = 0
        self.bad_lines = 0

    def poll(self) -> int:
        try:
            with open(self.path, "rb") as f:
                f.seek(self._offset)
                raw = f.read(READ_CHUNK)
        except FileNotFoundError:
            return 0
        end = raw.rfind(b"\n") + 1
        if end == 0:
            return 0
        self._offset += end
        text = raw[:end].decode("ascii", "replace")
        try:
            msgs = list(can.CanutilsLogReader(io.StringIO(text)))
        except (ValueError, IndexError):  # a bad line: parse one by one, and count the bad ones
            msgs = []
            for line in text.splitlines():
                try:
                    msgs += can.CanutilsLogReader(io.StringIO(line + "\n"))
                except (ValueError, IndexError):
                    self.bad_lines += 1
        n = 0
        for m in msgs:
            self.stats.feed(m.timestamp, m.arbitration_id, bytes(m.data), is_error=m.is_error_frame,
                            is_rx=m.is_rx)
            n += 1
        return n


class RunSource:
    """The state of one run as far as its folder shows it, refreshed by poll()."""

    def __init__(self, run_dir: str | Path, *, window_s: float = 5.0) -> None:
        self.path = Path(run_dir)
        if not self.path.is_dir():
            raise RigError(f"{self.path}: no such run folder")
        self.window_s = window_s
        self.meta: dict[str, Any] | None = None
        self.limits: Limits = limits_from_config(None)
        self.fields: Fields | None = None
        self.units: dict[str, str] = {}
        self.rows = 0  # rows read so far
        self.last: np.ndarray | None = None
        self.history: deque[np.ndarray] = deque(maxlen=int(window_s * 1000))
        self.totals: dict[str, float] = {}
        self.stop: dict[str, Any] | None = None
        self.bus = BusStats()
        self._bus_tail = _BusLogTail(self.path / RunFolder.TRACE, self.bus)
        self._follower: RecordFollower | _CsvFollower | None = None
        self._window: np.ndarray | None = None  # the history as one array, built on first use
        self.error: str | None = None

    # -- reading -------------------------------------------------------------------------------------
    def _load_meta(self) -> None:
        path = self.path / RunFolder.META
        try:
            meta = yaml.safe_load(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return
        except yaml.YAMLError:  # caught mid-write: next poll
            return
        if not isinstance(meta, dict):
            return
        self.meta = meta
        self.limits = limits_from_config(meta.get("config"))
        rate = self.limits.rate_hz or 1000.0
        self.history = deque(self.history, maxlen=max(10, int(self.window_s * rate)))
        self.bus.bitrate = self.limits.bitrate
        self.bus.kinds = self.limits.node_kinds()
        if meta.get("backend") == "sim":  # lockstep (paced or not): the run's t is the SYNC count's
            self.bus.period = 1.0 / rate

    def _open_follower(self) -> None:
        if (self.path / RECORD).exists():
            self._follower = RecordFollower(self.path / RECORD)
        elif (self.path / RunFolder.SAMPLES).exists():
            self._follower = _CsvFollower(self.path / RunFolder.SAMPLES)

    def poll(self) -> int:
        """Read what is new; the number of new sample rows."""
        if self.meta is None:
            self._load_meta()
        if self._follower is None:
            self._open_follower()
        new = 0
        if self._follower is not None:
            try:
                data = self._follower.poll()
            except (RecordError, ValueError) as exc:
                self.error = str(exc)
                data = np.empty((0, 0))
            if self.fields is None:
                if isinstance(self._follower, RecordFollower) and self._follower.columns is not None:
                    self.fields = Fields([c.name for c in self._follower.columns])
                    self.units = {c.name: c.unit for c in self._follower.columns}
                elif isinstance(self._follower, _CsvFollower) and self._follower.names is not None:
                    self.fields = Fields(self._follower.names)
            if len(data) and data.shape[1]:
                self._take(data)
                new = len(data)
        self._bus_tail.poll()
        if self.stop is None:
            try:
                self.stop = json.loads((self.path / RunFolder.STOP).read_text(encoding="utf-8"))
            except (FileNotFoundError, json.JSONDecodeError):  # not yet, or caught mid-write
                pass
        return new

    def _take(self, data: np.ndarray) -> None:
        assert self.fields is not None
        self.rows += len(data)
        self.last = data[-1]
        self.history.extend(data[-self.history.maxlen:] if self.history.maxlen else data)
        self._window = None
        for name in ("missing", "stale", "overrun"):
            i = self.fields.at(name)
            if i is not None:
                self.totals[name] = self.totals.get(name, 0.0) + float(np.nansum(data[:, i]))

    # -- what the views ask --------------------------------------------------------------------------
    @property
    def pid(self) -> int | None:
        pid = (self.meta or {}).get("pid")
        return pid if isinstance(pid, int) and pid > 0 else None

    def alive(self) -> bool | None:
        """Whether the run's process still exists (None when the folder names none)."""
        if self.pid is None:
            return None
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def value(self, name: str) -> float | None:
        if self.fields is None or self.last is None:
            return None
        return self.fields.get(self.last, name)

    def joints(self, prefix: str) -> list[float] | None:
        if self.fields is None or self.last is None:
            return None
        return self.fields.joints(self.last, prefix)

    def series(self, name: str) -> np.ndarray | None:
        """The last window of one column (oldest first)."""
        if self.fields is None or not self.history:
            return None
        i = self.fields.at(name)
        if i is None:
            return None
        if self._window is None:
            self._window = np.array(self.history)
        return self._window[:, i]

    def percentiles(self, name: str, qs: Sequence[float]) -> list[float] | None:
        s = self.series(name)
        if s is None or not np.isfinite(s).any():
            return None
        return [float(v) for v in np.nanpercentile(s, qs)]

    @property
    def n_joints(self) -> int:
        if self.fields is not None and self.fields.n_joints:
            return self.fields.n_joints
        return len(self.limits.joint_names)

    def status(self) -> tuple[str, str]:
        """(state, one line): running / completed / tripped / gone / waiting."""
        if self.stop is not None:
            line = str(self.stop.get("message") or self.stop.get("reason") or "stopped")
            return ("completed", line) if self.stop.get("ok") else ("tripped", line)
        if self.alive() is False:
            return "gone", f"the run's process {self.pid} is gone and left no {RunFolder.STOP}"
        if self.rows == 0:
            return "waiting", "waiting for the first sample"
        return "running", f"cycle {int(self.value('cycle') or 0)}"

"""A run's folder: samples, bus trace, resolved config and metadata, metrics, the reason it stopped."""

from __future__ import annotations

import datetime as _dt
import functools
import json
import platform
import subprocess
import threading
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rig.config import RigConfig

from . import space
from .samples import SampleWriter, read_samples


@dataclass(frozen=True)
class StopReason:
    """Why a run ended. `ok` is true only for a run that completed its experiment."""

    ok: bool
    reason: str
    cycle: int | None = None
    t: float | None = None
    check: str | None = None
    value: float | None = None
    limit: float | None = None

    def line(self) -> str:
        if self.ok:
            return self.reason
        where = []
        if self.check:
            where.append(f"check {self.check}")
        if self.value is not None:
            where.append(f"value {self.value:.6g}")
        if self.limit is not None:
            where.append(f"limit {self.limit:.6g}")
        if self.cycle is not None:
            where.append(f"cycle {self.cycle}")
        if self.t is not None:
            where.append(f"t = {self.t:.4f} s")
        return self.reason + (f" ({', '.join(where)})" if where else "")


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    """The versions of what runs; looked up once per process (a git subprocess and six metadata reads)."""
    out = {"python": platform.python_version()}
    for dist in ("uarm-rig", "python-can", "cantools", "numpy", "scipy", "pyserial", "pydantic"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    try:
        here = Path(__file__).resolve().parent
        out["git"] = subprocess.run(
            ["git", "-C", str(here), "describe", "--always", "--dirty"],
            capture_output=True, text=True, timeout=5, check=False,
        ).stdout.strip() or "unknown"
    except (OSError, subprocess.TimeoutExpired):
        out["git"] = "unknown"
    return out


_prefetch: threading.Thread | None = None


def prefetch_versions() -> None:
    """Start the versions' look-up in a thread, once per process: the git subprocess and the metadata
    reads (~45 ms in a process's first run) then overlap the run's set-up before meta.yaml is written."""
    global _prefetch
    if _prefetch is None and _versions.cache_info().currsize == 0:
        _prefetch = threading.Thread(target=_versions, name="versions", daemon=True)
        _prefetch.start()


def versions() -> dict[str, str]:
    """_versions(), after a prefetch under way has finished (so it is computed once)."""
    if _prefetch is not None:
        _prefetch.join()
    return dict(_versions())


class RunFolder:
    """Creates `base/<timestamp>-<label>/` and owns the files in it."""

    SAMPLES = "samples.csv"
    TRACE = "bus.log"
    META = "meta.yaml"
    METRICS = "metrics.json"
    STOP = "stop.json"
    MAT = "samples.mat"
    CATALOGUE = "catalogue.dbc"
    TRACEBACK = "traceback.txt"

    def __init__(self, path: Path) -> None:
        self.path = path

    @classmethod
    def create(cls, base: str | Path, label: str, *, exact: bool = False) -> RunFolder:
        """A new folder under base (or exactly `base` when exact), never reusing an existing one."""
        base = Path(base)
        if exact:
            path = base
        else:
            stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            path = base / f"{stamp}-{label}"
            n = 1
            while path.exists():
                n += 1
                path = base / f"{stamp}-{label}-{n}"
        path.mkdir(parents=True, exist_ok=exact)
        prefetch_versions()  # meta.yaml follows once the rig is made
        return cls(path)

    def file(self, name: str) -> Path:
        return self.path / name

    def write_meta(self, cfg: RigConfig, **extra: Any) -> None:
        meta = {
            "created": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "versions": versions(),
            **extra,
            "config": cfg.model_dump(mode="json"),
        }
        dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's: ~4x faster, same text
        space.write_text(self.file(self.META), yaml.dump(meta, Dumper=dumper, sort_keys=False))

    def samples(self, columns: list[str]) -> SampleWriter:
        return SampleWriter(self.file(self.SAMPLES), columns)

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        space.write_text(self.file(self.METRICS), json.dumps(metrics, indent=2) + "\n")
        space.release(self.path)  # the run's last file: the rooms not used (traceback.txt's) go back

    def write_stop(self, stop: StopReason) -> None:
        """stop.json, into the room reserved for it at the start (rig.runlog.space.claim): it lands on a
        full disk too. A reason too long for the room is cut (the room is 16 KiB; a reason is a line)."""
        data = asdict(stop) | {"message": stop.line()}
        text = json.dumps(data, indent=2) + "\n"
        room = space.RESERVED[self.STOP]
        if len(text.encode("utf-8")) > room:
            cut = room // 4  # reason and message both appear, and JSON escapes may double a character
            data |= {"reason": stop.reason[:cut] + " ...", "message": stop.line()[:cut] + " ..."}
            text = json.dumps(data, indent=2) + "\n"
        space.write_text(self.file(self.STOP), text)

    def write_traceback(self, text: str) -> Path:
        """traceback.txt (an unexpected exception), into its reserved room; its path."""
        path = self.file(self.TRACEBACK)
        space.write_text(path, text[-space.RESERVED[self.TRACEBACK]:])
        return path

    def write_mat(self) -> Path:
        """samples.csv again as a MATLAB file (the lab's tools are MATLAB), one variable per column."""
        from .export import write_mat

        cols = read_samples(self.file(self.SAMPLES))
        out = self.file(self.MAT)
        write_mat(out, list(cols), np.column_stack(list(cols.values())) if cols else np.empty((0, 0)))
        return out

"""Cleaning a runs folder: which run folders to remove by count (keep the newest N) or age.

Only a run folder is ever a candidate: a direct child folder holding a run's record (samples.bin) or its
meta.yaml. Anything else under the runs folder (a file, a folder of one's own) is left alone, and so is a
run whose process is still alive (meta.yaml's pid, no stop.json yet). A run's time is its meta.yaml's
modification time (written as it starts), else its folder's.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from rig.errors import RigError

_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400, "w": 7 * 86400}


@dataclass(frozen=True)
class Run:
    path: Path
    time: float  # s since the epoch
    bytes: int


def parse_age(text: str) -> float:
    """`30m`, `12h`, `7d`, `2w` (or plain seconds) -> seconds; anything else is a ValueError."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([smhdw]?)\s*", text)
    if not m:
        raise ValueError(f"{text!r} is not an age: expected a number and one of s, m, h, d, w (e.g. 7d)")
    return float(m.group(1)) * _UNITS[m.group(2) or "s"]


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and not p.is_symlink())


def _alive(folder: Path) -> bool:
    """The run is still going: no stop.json and its process (meta.yaml's pid) exists."""
    meta = folder / "meta.yaml"
    if (folder / "stop.json").exists() or not meta.is_file():
        return False
    m = re.search(r"^pid: (\d+)$", meta.read_text(encoding="utf-8", errors="replace"), re.MULTILINE)
    if not m:
        return False
    try:
        os.kill(int(m.group(1)), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def runs(base: str | Path) -> list[Run]:
    """The run folders directly under base, newest first."""
    base = Path(base)
    if not base.is_dir():
        raise RigError(f"no runs folder at {base}")
    out = []
    for child in base.iterdir():
        if child.is_symlink() or not child.is_dir():
            continue
        meta = child / "meta.yaml"
        if not (meta.is_file() or (child / "samples.bin").is_file()):
            continue
        out.append(Run(child, (meta if meta.is_file() else child).stat().st_mtime, _size(child)))
    return sorted(out, key=lambda r: (r.time, r.path.name), reverse=True)


def select(base: str | Path, *, keep: int | None = None, older_than_s: float | None = None,
           now: float | None = None) -> list[Run]:
    """The runs to remove: beyond the newest `keep`, and (when given too) older than `older_than_s`."""
    if keep is None and older_than_s is None:
        raise RigError("say which runs to remove: --keep N (the newest N stay) and/or --older-than AGE")
    now = time.time() if now is None else now
    found = runs(base)
    chosen = []
    for i, run in enumerate(found):
        if keep is not None and i < keep:
            continue
        if older_than_s is not None and now - run.time <= older_than_s:
            continue
        if _alive(run.path):
            continue
        chosen.append(run)
    return chosen


def remove(run: Run) -> None:
    try:
        shutil.rmtree(run.path)
    except OSError as exc:
        raise RigError(f"cannot remove {run.path}: {exc.strerror or exc}") from None

"""A small on-disk cache of derived data (the catalogue's checked specs), so a start skips cantools.

Entries are JSON (loading one runs no code), one file per key in a folder only this user can write:
$UARM_RIG_CACHE, else $XDG_CACHE_HOME/uarm-rig, else ~/.cache/uarm-rig. The key is a hash of every input
(the DBC's bytes, the code that derives from it, cantools' own file), and the file holds its key again, so
a changed input is a miss, never a stale hit. A file another user could have written is ignored. Writes go
through a temporary file and a rename: a reader sees a whole entry or none. Any OS error means no cache
(a read-only home, a full disk): the caller derives the data as it would without one.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from importlib.util import find_spec
from pathlib import Path
from typing import Any

FORMAT = 1  # bumped when an entry's layout changes


def folder() -> Path:
    if os.environ.get("UARM_RIG_CACHE"):
        return Path(os.environ["UARM_RIG_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "uarm-rig"


def cantools_stamp() -> bytes:
    """Which cantools would parse the DBC (its file's size and time): an upgrade is a new key."""
    spec = find_spec("cantools")
    if spec is None or not spec.origin:
        return b"no cantools"
    st = os.stat(spec.origin)
    return f"{spec.origin}:{st.st_size}:{st.st_mtime_ns}".encode()


def _path(kind: str, key: str) -> Path:
    return folder() / f"{kind}-{key[:32]}.json"


def _trusted(fd: int) -> bool:
    st = os.fstat(fd)
    return (stat.S_ISREG(st.st_mode) and st.st_uid == os.getuid()
            and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH))


def load(kind: str, key: str) -> Any | None:
    """The data stored under `key`, or None (absent, unreadable, not ours, another key, not JSON)."""
    if os.environ.get("UARM_RIG_CACHE") == "off":
        return None
    try:
        with open(_path(kind, key), "rb") as f:
            if not _trusted(f.fileno()):
                return None
            entry = json.loads(f.read())
    except (OSError, ValueError):
        return None
    if not isinstance(entry, dict) or entry.get("format") != FORMAT or entry.get("key") != key:
        return None
    return entry.get("data")


def store(kind: str, key: str, data: Any) -> None:
    """Keep `data` under `key`; silently nothing when the folder cannot be written."""
    if os.environ.get("UARM_RIG_CACHE") == "off":
        return
    target = _path(kind, key)
    try:
        target.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{kind}-", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump({"format": FORMAT, "key": key, "data": data}, f)
            os.replace(tmp, target)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        pass

"""Which calibration a run used: the file's path and a hash of its bytes, for the run's meta.yaml."""

from __future__ import annotations

import hashlib
from pathlib import Path


def file_record(path: str | Path | None) -> dict | None:
    """{path, sha256} of a calibration file (None when none is configured); a file that cannot be read
    is recorded as such rather than failing the run, which loads (and checks) it anyway."""
    if path is None:
        return None
    p = Path(path)
    try:
        digest = hashlib.sha256(p.read_bytes()).hexdigest()
    except OSError as exc:
        return {"path": str(p.resolve()), "sha256": None, "error": exc.strerror}
    return {"path": str(p.resolve()), "sha256": digest}

"""samples.csv and samples.mat from a run's binary record: at the end of a run, or for a killed one."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import space, textcore
from .matfile import write_mat5
from .record import read_record

RECORD = "samples.bin"
CSV = "samples.csv"
MAT = "samples.mat"


def write_csv(path: Path, names: Sequence[str], data: np.ndarray, core: str = "auto") -> None:
    """One line per row; each number as Python's repr of the float (the shortest exact form).

    The lines below are the reference; rig._ctext writes the same bytes for a float64 table without
    CPython's dtoa (repr is most of what a run spends after its loop; docs/performance.md, issue 26).
    """
    ctext = textcore.module(core)
    header = ",".join(names)
    if ctext is not None and data.dtype == np.float64 and data.ndim == 2:
        body = ctext.csv_body(np.ascontiguousarray(data))
        space.write_bytes(path, header.encode("utf-8") + b"\n" + body)
        return
    lines = [header]
    lines += [",".join(map(repr, row)) for row in data.tolist()]
    space.write_text(path, "\n".join(lines) + "\n")


def matlab_name(name: str) -> str:
    safe = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return safe if safe[:1].isalpha() else f"v_{safe}"


def write_mat(path: Path, names: Sequence[str], data: np.ndarray, units: Sequence[str] = ()) -> None:
    """The same columns for MATLAB (the lab's tools), one variable per column, and `units` as a cell of
    "name: unit" strings; uncompressed: a run's file is a few MB, and compressing it cost more than the
    whole run's control loop. The bytes are scipy.io.savemat's (rig.runlog.matfile), without its import."""
    vectors = {matlab_name(k): data[:, j] for j, k in enumerate(names)}
    cells = {"units": [f"{n}: {u}" for n, u in zip(names, units, strict=True)]} if units else None
    write_mat5(path, vectors, cells)


def export_run(folder: str | Path) -> tuple[Path, Path, int]:
    """Write samples.csv and samples.mat of a run folder from its samples.bin; return them and the
    number of rows. A torn last record (a killed run) is dropped."""
    folder = Path(folder)
    rec = read_record(folder / RECORD)
    names = rec.names
    csv_path, mat_path = folder / CSV, folder / MAT
    write_csv(csv_path, names, rec.data)
    write_mat(mat_path, names, rec.data, [c.unit for c in rec.columns])
    space.release(folder)  # a killed run's rooms (its stop.json's too) go back
    return csv_path, mat_path, len(rec.data)

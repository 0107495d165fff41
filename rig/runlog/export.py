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
INT_COLS = 1  # the record's first column is the cycle counter (rig.experiment.row): written as an integer


def csv_header(names: Sequence[str], units: Sequence[str] = ()) -> str:
    """samples.csv's first line: each column's name with its SI unit in brackets (`t [s]`, `tau1 [N·m]`),
    a unitless one (cycle, flags, counts) by its name alone; read_samples keys the columns by name."""
    if not units:
        return ",".join(names)
    return ",".join(f"{n} [{u}]" if u else n for n, u in zip(names, units, strict=True))


def _integral(v: float) -> str:
    return str(int(v)) if abs(v) < 2.0 ** 53 and v == int(v) else repr(v)


def write_csv(path: Path, names: Sequence[str], data: np.ndarray, core: str = "auto", *,
              units: Sequence[str] = (), int_cols: int = 0) -> None:
    """One line per row; each number as Python's repr of the float (the shortest exact form), the first
    `int_cols` columns (the cycle counter) as integers; the header names the units (csv_header).

    The lines below are the reference; rig._ctext writes the same bytes for a float64 table without
    CPython's dtoa (repr is most of what a run spends after its loop; docs/performance.md, issue 26).
    """
    ctext = textcore.module(core)
    header = csv_header(names, units)
    if ctext is not None and data.dtype == np.float64 and data.ndim == 2:
        body = ctext.csv_body(np.ascontiguousarray(data), int_cols)
        space.write_bytes(path, header.encode("utf-8") + b"\n" + body)
        return
    lines = [header]
    for row in data.tolist():
        lines.append(",".join([*map(_integral, row[:int_cols]), *map(repr, row[int_cols:])]))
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
    write_csv(csv_path, names, rec.data, units=[c.unit for c in rec.columns], int_cols=INT_COLS)
    write_mat(mat_path, names, rec.data, [c.unit for c in rec.columns])
    space.release(folder)  # a killed run's rooms (its stop.json's too) go back
    return csv_path, mat_path, len(rec.data)

"""Per-cycle samples as CSV, one flushed line per cycle; the reader tolerates a torn last line.

A flush per line puts every completed cycle in the kernel's hands, so even SIGKILL keeps it; the cost is
one write(2) per cycle (a few µs), well inside a 1 ms period.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np


class SampleWriter:
    """Writes rows of floats under a fixed header."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = tuple(columns)
        self._file = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115 - closed in close()
        self._file.write(",".join(self.columns) + "\n")
        self._file.flush()
        self.rows = 0

    def write(self, values: Sequence[float | Sequence[float] | np.ndarray]) -> None:
        """One row: floats, and arrays (or lists, tuples) of floats that fill consecutive columns.

        Arrays are taken whole by tolist(): unpacking one with * makes a numpy scalar per value, which
        costs more here than the line's formatting.
        """
        row: list = []
        for v in values.tolist() if isinstance(values, np.ndarray) else values:
            kind = type(v)  # exact types first: isinstance on every value costs more than the join
            if kind is float:
                row.append(v)
            elif kind is np.ndarray:
                row += v.tolist()
            elif kind is list or kind is tuple or isinstance(v, list | tuple | np.ndarray):
                row += v.tolist() if isinstance(v, np.ndarray) else v
            else:
                row.append(v)
        if len(row) != len(self.columns):
            raise ValueError(f"sample row has {len(row)} values, header has {len(self.columns)}")
        # float(): ints, bools and numpy scalars as Python floats, whose repr is the shortest exact form
        # (numpy's is not).
        self._file.write(",".join(map(repr, map(float, row))) + "\n")
        self._file.flush()
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> SampleWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_samples(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a samples CSV as arrays. A last line cut short by a crash is dropped, not an error."""
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    # the names without their units: "t [s]" is column t (rig.runlog.export.csv_header)
    header = [name.split(" [", 1)[0] for name in next(csv.reader(io.StringIO(lines[0])))]
    # Every row is written with its newline in one call: a last line without one was cut by a crash.
    body = lines[1:-1] if len(lines) > 1 else []
    data = _parse_fast(body, len(header))
    if data is None:  # not a plain table: the line-by-line parse names the bad line
        data = _parse_checked(body, header, path)
    return {name: data[:, j] for j, name in enumerate(header)}


def _parse_fast(body: list[str], width: int) -> np.ndarray | None:
    """numpy's C parser over the whole body (~30 % faster for a run's 4000 rows); None if it is not a
    table of `width` numbers. Its conversion is correctly rounded, as float() is: the same values."""
    if not any(body):
        return None
    try:
        data = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", dtype=float, ndmin=2, comments=None)
    except ValueError:
        return None
    return data if data.shape[1] == width else None


def _parse_checked(body: list[str], header: list[str], path: str | Path) -> np.ndarray:
    rows: list[list[float]] = []
    for i, line in enumerate(body):
        if not line:
            continue
        parts = line.split(",")
        if len(parts) != len(header):
            raise ValueError(f"{path}: line {i + 2} has {len(parts)} fields, header has {len(header)}")
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise ValueError(f"{path}: line {i + 2} is not numeric") from None
    return np.array(rows, dtype=float).reshape(len(rows), len(header))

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

    def write(self, values: Sequence[float]) -> None:
        if len(values) != len(self.columns):
            raise ValueError(f"sample row has {len(values)} values, header has {len(self.columns)}")
        # tolist() gives Python floats, whose repr is the shortest exact form (numpy's is not).
        self._file.write(",".join(map(repr, np.asarray(values, dtype=float).tolist())) + "\n")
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
    header = next(csv.reader(io.StringIO(lines[0])))
    # Every row is written with its newline in one call: a last line without one was cut by a crash.
    body = lines[1:-1] if len(lines) > 1 else []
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
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: data[:, j] for j, name in enumerate(header)}

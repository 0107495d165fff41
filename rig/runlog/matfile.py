"""A MATLAB level-5 MAT-file of row vectors and one cell row of strings: what samples.mat holds.

Written here rather than by scipy.io.savemat because importing scipy.io is most of what a `rig run`
spends on samples.mat (0.3-0.8 s on this machine, against ~2 ms to write the file); the bytes are
savemat's own for these variables (uncompressed, oned_as="row", strings as UTF-8 char rows), after the
header's creation time: tests/runlog/test_matfile.py compares them, and reads the file with loadmat.

Layout (little-endian), per the MAT-file format: a 128-byte header (text, subsystem offset, version
0x0100, "IM"), then one miMATRIX element per variable: array flags (class), dimensions, name, data.
"""

from __future__ import annotations

import os
import struct
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from . import space

MI_INT8, MI_INT32, MI_UINT32, MI_DOUBLE, MI_MATRIX, MI_UTF8 = 1, 5, 6, 9, 14, 16
MX_CELL, MX_CHAR, MX_DOUBLE = 1, 4, 6

_TAG = struct.Struct("<II")


def _element(kind: int, data: bytes) -> bytes:
    """A data element: the small format (tag and up to 4 bytes in 8) when it fits, else tag + padded data."""
    if len(data) <= 4:
        return struct.pack("<HH", kind, len(data)) + data + b"\0" * (4 - len(data))
    return _TAG.pack(kind, len(data)) + data + b"\0" * (-len(data) % 8)


def _name(name: str) -> bytes:
    raw = name.encode("ascii")
    if not raw:  # a cell's element: savemat writes the empty name in the long format
        return _TAG.pack(MI_INT8, 0)
    return _element(MI_INT8, raw)


def _matrix(cls: int, dims: tuple[int, int], name: str, body: bytes) -> bytes:
    flags = _TAG.pack(MI_UINT32, 8) + struct.pack("<II", cls, 0)
    shape = _TAG.pack(MI_INT32, 8) + struct.pack("<ii", *dims)
    content = flags + shape + _name(name) + body
    return _TAG.pack(MI_MATRIX, len(content)) + content


def _vector(name: str, values: np.ndarray) -> bytes:
    raw = np.ascontiguousarray(values, dtype="<f8").tobytes()
    dims = (1, len(values)) if len(values) else (0, 0)  # savemat's shape for an empty vector
    return _matrix(MX_DOUBLE, dims, name, _element(MI_DOUBLE, raw))


def _char_row(text: str) -> bytes:
    return _matrix(MX_CHAR, (1, len(text)), "", _element(MI_UTF8, text.encode("utf-8")))


def _cell_row(name: str, texts: Sequence[str]) -> bytes:
    return _matrix(MX_CELL, (1, len(texts)), name, b"".join(_char_row(t) for t in texts))


def header() -> bytes:
    text = f"MATLAB 5.0 MAT-file Platform: {os.name}, Created on: {time.asctime()}".encode("ascii")
    return text[:116].ljust(116, b"\0") + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"


def write_mat5(path: Path, vectors: Mapping[str, np.ndarray],
               cells: Mapping[str, Sequence[str]] | None = None) -> None:
    """Each of `vectors` (1-D, float64) as a 1 x N double, then each of `cells` as a 1 x n cell of char
    rows, in that order; one write."""
    parts = [header()]
    parts += [_vector(name, np.asarray(v).reshape(-1)) for name, v in vectors.items()]
    parts += [_cell_row(name, list(texts)) for name, texts in (cells or {}).items()]
    space.write_bytes(Path(path), b"".join(parts))  # into its reserve when the run made one

"""The per-cycle sample record: fixed-size binary rows stored in a shared mapping of the file, safe
against SIGKILL.

Layout of `samples.bin` (little-endian):

    b"UARMREC1"                magic, 8 bytes
    uint32 H                   length of the JSON header that follows
    H bytes of JSON            {"format", "version", "columns": [{"name", "unit"}...], "row_bytes"},
                               padded with spaces so the first row starts at a multiple of 8
    rows                       each: len(columns) float64 values, then a uint64 commit word = the row's
                               index XOR COMMIT_KEY

A row is in the kernel's page cache as soon as it is stored (the mapping is shared with the file), so a
SIGKILL of the writer loses nothing already appended; user space holds no buffer. A row is valid only
when it is complete and its commit word matches its index: a torn last row (a crash between the values
and the word, a disk that zero-filled a block) and the zero tail the writer reserves ahead are dropped by
every reader, never returned as data. The run's samples.csv and samples.mat are produced from this file
when the run ends, and by `rig export RUN_DIR` for a run that was killed.
"""

from __future__ import annotations

import errno
import json
import mmap
import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import textcore

MAGIC = b"UARMREC1"
VERSION = 1
COMMIT_KEY = 0x5541524D_5245_4331  # "UARMREC1": a zero-filled row can never pass as committed
_LEN = struct.Struct("<I")
MAX_HEADER = 1 << 20  # a header longer than this is not one of ours


class RecordError(ValueError):
    """A file that is not a sample record, or a row that does not fit the header; names the file."""


@dataclass(frozen=True)
class Column:
    name: str
    unit: str  # SI, "" for a count or a flag


def _header(columns: Sequence[Column]) -> bytes:
    names = [c.name for c in columns]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise RecordError(f"record columns repeat: {', '.join(dup)}")
    body = json.dumps({
        "format": "uarm-sample-record",
        "version": VERSION,
        "columns": [{"name": c.name, "unit": c.unit} for c in columns],
        "row_bytes": 8 * len(columns) + 8,
    }).encode("utf-8")
    pad = -(len(MAGIC) + _LEN.size + len(body)) % 8
    body += b" " * pad
    return MAGIC + _LEN.pack(len(body)) + body


class RecordWriter:
    """Appends one row per cycle. `append` is the hot path: the row packed into a shared mapping of the
    file (no system call), its commit word stored after it.

    The file is mapped MAP_SHARED, so a store is in the kernel's page cache the moment it is made: a
    SIGKILL loses no completed row, as a write(2) would not, and a reader in another process (the
    monitor) sees it at once. That costs one write(2) less per cycle. Room for
    `rows_hint` rows (the run's length, say) is reserved at open with posix_fallocate, and more by
    doubling when it runs out, so a full disk is an OSError at open or growth, never a SIGBUS while
    storing. close() truncates the file to the rows appended; a killed run's file keeps its reserved
    zero tail, which no reader takes for a row (its commit words are zero). Where the file cannot be
    mapped (a filesystem without mmap), each row is one write(2) instead, as the same bytes.
    """

    GROW_ROWS = 1024  # rows reserved at least, at open and at each growth

    def __init__(self, path: str | Path, columns: Sequence[Column], *, rows_hint: int = 0,
                 core: str = "auto") -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        width = self._width = len(self.columns)
        self._row_bytes = 8 * width + 8
        self._pack = struct.Struct(f"<{width}dQ").pack
        ctext = textcore.module(core)  # its store_row: the two pack_into below in one C call
        self._store = ctext.store_row if ctext is not None else self._store_row
        self._values_into = struct.Struct(f"<{width}d").pack_into
        self._word_into = struct.Struct("<Q").pack_into
        self._word_at = 8 * width
        self._fd: int | None = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        head = _header(self.columns)
        self._write_all(head)
        self._start = len(head)
        self.rows = 0
        self._map: mmap.mmap | None = None
        self._capacity = 0  # rows the mapping has room for
        self._kept: list[bytes] = []  # the rows, when written instead of mapped
        self._closed_rows: bytes | None = None  # the mapped rows, copied out at close
        try:
            self._reserve(max(rows_hint, self.GROW_ROWS))
        except RecordError:
            self.close()
            raise
        except (OSError, ValueError):  # no fallocate or no mmap on this file: rows are written
            self._map = None
            if os.fstat(self._fd).st_size > self._start:  # reserved, then not mappable: give it back
                os.ftruncate(self._fd, self._start)

    def append(self, values: Sequence[float]) -> None:
        """One row of exactly len(columns) numbers (floats, ints or bools)."""
        if len(values) != self._width:
            raise RecordError(f"{self.path}: row {self.rows} has {len(values)} values, the header "
                              f"has {self._width} columns")
        k = self.rows
        m = self._map
        if m is None:
            if self._fd is None:
                raise RecordError(f"{self.path}: the record is closed")
            row = self._pack(*values, k ^ COMMIT_KEY)
            self._write_all(row)
            self._kept.append(row)
        else:
            if k == self._capacity:
                self._reserve(2 * k)
                m = self._map
            self._store(m, self._start + k * self._row_bytes, values, k ^ COMMIT_KEY)
        self.rows = k + 1

    @property
    def mapping(self) -> mmap.mmap | None:
        """The shared mapping the rows go into (None where rows are written): to munlock it, say."""
        return self._map

    def _store_row(self, buffer: mmap.mmap, at: int, values: Sequence[float], word: int) -> None:
        """The row's values, then its commit word: until the word is stored the row does not count (a
        value that is not a number fails the first pack_into and leaves the row uncommitted)."""
        self._values_into(buffer, at, *values)
        self._word_into(buffer, at + self._word_at, word)

    def table(self) -> np.ndarray:
        """Every row appended so far, (rows, len(columns)) float64: what read_record gives for the file."""
        width = self._width
        if not self.rows:
            return np.empty((0, width))
        if self._map is not None:
            raw = np.frombuffer(self._map, dtype="<f8", count=self.rows * (width + 1), offset=self._start)
        else:
            rows = self._closed_rows if self._closed_rows is not None else b"".join(self._kept)
            raw = np.frombuffer(rows, dtype="<f8")
        return np.ascontiguousarray(raw.reshape(self.rows, width + 1)[:, :width], dtype=float)

    def _reserve(self, rows: int) -> None:
        """Room for `rows` rows in the file (allocated on disk) and in the mapping."""
        assert self._fd is not None
        size = self._start + rows * self._row_bytes
        try:
            os.posix_fallocate(self._fd, 0, size)
        except OSError as exc:
            # ext4 keeps what it allocated before it ran out, and may have moved the file's end: both
            # go back to the rows reserved before, so a full disk is not left full by the attempt
            os.ftruncate(self._fd, self._start + self._capacity * self._row_bytes)
            if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
                raise RecordError(f"{self.path}: no room on the disk for {rows} rows of the record "
                                  f"({size} bytes): {exc.strerror}") from None
            raise
        if self._map is None:
            self._map = mmap.mmap(self._fd, size, flags=mmap.MAP_SHARED | _POPULATE)
        else:
            self._map.resize(size)
        self._capacity = rows

    def _write_all(self, data: bytes) -> None:
        if self._fd is None:
            raise RecordError(f"{self.path}: the record is closed")
        view = memoryview(data)
        while view:  # a regular file takes it whole; loop for a short write all the same
            view = view[os.write(self._fd, view):]

    def close(self) -> None:
        if self._map is not None:
            end = self._start + self.rows * self._row_bytes
            self._closed_rows = self._map[self._start:end]  # table() after close: the run's end calls it
            self._map.close()
            self._map = None
            if self._fd is not None:
                os.ftruncate(self._fd, end)  # the reserved tail goes
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_POPULATE = getattr(mmap, "MAP_POPULATE", 0)  # Linux: the reserved pages faulted in at open, not per row


@dataclass(frozen=True)
class Record:
    """The committed rows of a record: data[i, j] is column j of cycle i."""

    path: Path
    columns: tuple[Column, ...]
    data: np.ndarray  # (rows, len(columns)) float64
    dropped_bytes: int  # a torn or uncommitted tail, not returned

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.columns)

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise RecordError(f"{self.path}: no column {name!r}") from None

    def as_dict(self) -> dict[str, np.ndarray]:
        return {c.name: self.data[:, j] for j, c in enumerate(self.columns)}


def _parse_header(path: Path, head: bytes) -> tuple[tuple[Column, ...], int] | None:
    """(columns, offset of the first row), None while the header is not all written yet."""
    if len(head) < len(MAGIC) + _LEN.size:
        if MAGIC.startswith(head[: len(MAGIC)]):
            return None
        raise RecordError(f"{path}: not a sample record (no {MAGIC.decode()} magic)")
    if head[: len(MAGIC)] != MAGIC:
        raise RecordError(f"{path}: not a sample record (no {MAGIC.decode()} magic)")
    (length,) = _LEN.unpack_from(head, len(MAGIC))
    if length > MAX_HEADER:
        raise RecordError(f"{path}: header length {length} is beyond {MAX_HEADER} bytes")
    start = len(MAGIC) + _LEN.size
    if len(head) < start + length:
        return None
    try:
        meta = json.loads(head[start:start + length].decode("utf-8"))
        if meta.get("format") != "uarm-sample-record" or meta.get("version") != VERSION:
            raise RecordError(f"{path}: record format {meta.get('format')!r} version "
                              f"{meta.get('version')!r}, expected uarm-sample-record {VERSION}")
        columns = tuple(Column(str(c["name"]), str(c["unit"])) for c in meta["columns"])
        if meta["row_bytes"] != 8 * len(columns) + 8:
            raise RecordError(f"{path}: row_bytes {meta['row_bytes']} does not fit {len(columns)} columns")
    except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise RecordError(f"{path}: bad record header: {exc}") from None
    return columns, start + length


def _committed(raw: bytes, width: int, first: int) -> tuple[np.ndarray, int]:
    """Rows of `raw` (whole rows only) up to the first whose commit word is not its index; and the
    number of bytes left over after them."""
    row_bytes = 8 * width + 8
    n = len(raw) // row_bytes
    if n == 0:
        return np.empty((0, width)), len(raw)
    table = np.frombuffer(raw, dtype="<u8", count=n * (width + 1)).reshape(n, width + 1)
    expected = (np.arange(first, first + n, dtype=np.uint64)) ^ np.uint64(COMMIT_KEY)
    bad = np.flatnonzero(table[:, width] != expected)
    good = int(bad[0]) if bad.size else n
    values = table[:good, :width].view("<f8").astype(float)
    return values, len(raw) - good * row_bytes


def read_record(path: str | Path) -> Record:
    """Every committed row of a record; a torn or uncommitted tail is counted in dropped_bytes."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RecordError(f"{path}: cannot read: {exc.strerror or exc}") from None
    parsed = _parse_header(path, raw[: len(MAGIC) + _LEN.size + MAX_HEADER])
    if parsed is None:
        raise RecordError(f"{path}: the record's header is incomplete ({len(raw)} bytes)")
    columns, offset = parsed
    data, left = _committed(raw[offset:], len(columns), 0)
    return Record(path, columns, data, left)


class RecordFollower:
    """Reads a record while its writer is still appending (a monitor in another process).

    poll() returns the rows committed since the last call; it never blocks and never returns a row
    that is not complete.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.columns: tuple[Column, ...] | None = None
        self._offset = 0
        self.rows = 0

    def poll(self) -> np.ndarray:
        try:
            with open(self.path, "rb") as f:
                if self.columns is None:
                    parsed = _parse_header(self.path, f.read(len(MAGIC) + _LEN.size + MAX_HEADER))
                    if parsed is None:
                        return np.empty((0, 0))
                    self.columns, self._offset = parsed
                width = len(self.columns)
                row_bytes = 8 * width + 8
                f.seek(self._offset)
                raw = f.read()
        except FileNotFoundError:
            return np.empty((0, 0))
        data, _ = _committed(raw[: len(raw) // row_bytes * row_bytes], width, self.rows)
        self.rows += len(data)
        self._offset += len(data) * row_bytes
        return data

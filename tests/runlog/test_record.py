"""The binary sample record: what is written is read back exactly; a torn or uncommitted tail never is."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from rig.runlog.record import Column, RecordError, RecordFollower, RecordWriter, read_record

COLS = (Column("t", "s"), Column("q1", "rad"), Column("flag", ""))


def _write(path, rows):
    with RecordWriter(path, COLS) as w:
        for r in rows:
            w.append(r)


def test_rows_read_back_bit_for_bit(tmp_path):
    rows = [(0.001 * k, math.sin(k) / 3.0, float(k % 2)) for k in range(100)] + [(1.0, math.nan, -math.inf)]
    _write(tmp_path / "r.bin", rows)
    rec = read_record(tmp_path / "r.bin")
    assert rec.names == ("t", "q1", "flag") and rec.columns[1].unit == "rad"
    assert rec.dropped_bytes == 0
    np.testing.assert_array_equal(rec.data, np.array(rows))  # float64 both ways: exact, NaN included
    assert rec.column("q1")[3] == math.sin(3) / 3.0


def test_the_writers_table_is_the_files_rows_bit_for_bit(tmp_path):
    rows = [(0.001 * k, math.sin(k) / 3.0, k % 2) for k in range(50)]
    rows += [(-0.0, math.nan, True), (5e-324, 1, 2)]
    with RecordWriter(tmp_path / "r.bin", COLS) as w:
        assert w.table().shape == (0, 3)
        for r in rows:
            w.append(r)
    table = w.table()  # after close too: the run's end reads it then
    file = read_record(tmp_path / "r.bin").data
    assert table.dtype == np.float64 and table.flags.c_contiguous
    assert table.tobytes() == file.tobytes()  # the same bits: -0.0 and the NaN's payload included


def test_a_torn_last_row_is_dropped_and_counted(tmp_path):
    path = tmp_path / "r.bin"
    _write(path, [(float(k), 0.0, 1.0) for k in range(10)])
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.truncate(size - 5)  # the last row cut inside its commit word
    rec = read_record(path)
    assert len(rec.data) == 9 and rec.dropped_bytes == 32 - 5  # a row is 3 floats + the commit word


def test_a_zero_filled_row_is_not_committed(tmp_path):
    path = tmp_path / "r.bin"
    _write(path, [(float(k), 0.0, 1.0) for k in range(4)])
    with open(path, "ab") as f:
        f.write(bytes(32 * 2))  # a block the disk zero-filled: whole rows, no commit word
    rec = read_record(path)
    assert len(rec.data) == 4 and rec.dropped_bytes == 64


def test_a_row_of_the_wrong_width_is_refused_naming_the_row(tmp_path):
    with RecordWriter(tmp_path / "r.bin", COLS) as w:
        w.append((0.0, 0.0, 0.0))
        with pytest.raises(RecordError, match="row 1 has 2 values"):
            w.append((0.0, 0.0))


@pytest.mark.parametrize("content, match", [
    (b"", "header is incomplete"),
    (b"samples,csv\n1,2\n", "not a sample record"),
    (b"UARMREC1\xff\xff\xff\x7f", "beyond"),
    (b"UARMREC1\x04\x00\x00\x00{{{{", "bad record header"),
])
def test_a_file_that_is_not_a_record_is_one_clear_error(tmp_path, content, match):
    path = tmp_path / "x.bin"
    path.write_bytes(content)
    with pytest.raises(RecordError, match=match):
        read_record(path)


def test_the_follower_returns_each_committed_row_once(tmp_path):
    path = tmp_path / "r.bin"
    follower = RecordFollower(path)
    assert follower.poll().shape == (0, 0)  # no file yet
    w = RecordWriter(path, COLS)
    assert len(follower.poll()) == 0 and follower.columns == COLS
    for k in range(5):
        w.append((float(k), 0.0, 0.0))
    os.write(os.open(path, os.O_WRONLY | os.O_APPEND), b"\x00" * 7)  # a torn tail: not yet a row
    first = follower.poll()
    np.testing.assert_array_equal(first[:, 0], np.arange(5.0))
    assert len(follower.poll()) == 0
    w.close()


def test_sigkill_loses_no_completed_row(tmp_path):
    """The writer reports each row after append returns; every reported row must be in the file."""
    path = tmp_path / "r.bin"
    code = textwrap.dedent(f"""
        import sys
        from rig.runlog.record import Column, RecordWriter
        w = RecordWriter({str(path)!r}, [Column("k", ""), Column("x", "")])
        k = 0
        while True:
            w.append((float(k), k * 0.5))
            sys.stdout.write(f"{{k}}\\n"); sys.stdout.flush()
            k += 1
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        last = -1
        while last < 2000 and time.monotonic() < deadline:
            last = int(proc.stdout.readline())
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert last >= 2000, "the writer did not get going within 30 s"
    rec = read_record(path)
    assert len(rec.data) >= last + 1  # every row reported done is there (more may be: written, not yet told)
    np.testing.assert_array_equal(rec.data[:, 0], np.arange(len(rec.data), dtype=float))


ROW_BYTES = 8 * len(COLS) + 8


def test_a_killed_writers_reserved_tail_is_no_row(tmp_path):
    """A run killed mid-way leaves the room reserved ahead as zeros: read back as dropped, never as rows."""
    path = tmp_path / "r.bin"
    code = textwrap.dedent(f"""
        import os, signal
        from rig.runlog.record import Column, RecordWriter
        columns = [Column(n, u) for n, u in {[(c.name, c.unit) for c in COLS]!r}]
        w = RecordWriter({str(path)!r}, columns, rows_hint=100)
        for k in range(37):
            w.append((float(k), k * 0.25, 1.0))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", code], timeout=60)
    assert proc.returncode == -signal.SIGKILL
    rec = read_record(path)
    np.testing.assert_array_equal(rec.data[:, 0], np.arange(37.0))
    # the writer reserves max(rows_hint, GROW_ROWS) rows: all but the 37 stored are the zero tail
    assert rec.dropped_bytes == (RecordWriter.GROW_ROWS - 37) * ROW_BYTES


def test_more_rows_than_reserved_grow_the_file(tmp_path):
    path = tmp_path / "r.bin"
    n = 2 * RecordWriter.GROW_ROWS + 3  # two growths past the first reservation
    rows = [(float(k), math.cos(k), float(k % 3)) for k in range(n)]
    with RecordWriter(path, COLS, rows_hint=10) as w:
        for r in rows:
            w.append(r)
        live = read_record(path)  # while open: the rows so far, the reserved tail dropped
        assert len(live.data) == n and live.dropped_bytes % ROW_BYTES == 0
    rec = read_record(path)
    assert rec.dropped_bytes == 0  # close() gave the reserved tail back
    np.testing.assert_array_equal(rec.data, np.array(rows))
    assert w.table().tobytes() == rec.data.tobytes()


def test_where_the_file_cannot_be_mapped_the_rows_are_written_as_the_same_bytes(tmp_path):
    """A FIFO can be neither reserved nor mapped (as a filesystem without mmap): each row is a write(2)."""
    rows = [(0.5 * k, -math.sin(k), float(k)) for k in range(20)]
    _write(tmp_path / "mapped.bin", rows)
    fifo = tmp_path / "fifo.bin"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # so that the writer's open does not wait
    try:
        with RecordWriter(fifo, COLS) as w:
            for r in rows:
                w.append(r)
            np.testing.assert_array_equal(w.table(), np.array(rows))
        got = b""
        while chunk := os.read(reader, 1 << 16):
            got += chunk
    finally:
        os.close(reader)
    assert got == (tmp_path / "mapped.bin").read_bytes()


def test_no_room_for_the_record_is_one_clear_error_at_open(tmp_path):
    """The room is reserved at open (posix_fallocate), so a full disk is a RecordError there, never a
    SIGBUS while a row is stored. A file-size limit stands in for the full disk."""
    path = tmp_path / "r.bin"
    code = textwrap.dedent(f"""
        import resource, signal
        from rig.runlog.record import Column, RecordError, RecordWriter
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))
        try:
            RecordWriter({str(path)!r}, [Column("k", "")], rows_hint=100_000)
        except RecordError as exc:
            print(exc)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert f"{path}: no room on the disk for 100000 rows" in proc.stdout

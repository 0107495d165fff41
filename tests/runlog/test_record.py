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

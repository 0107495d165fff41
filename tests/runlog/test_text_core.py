"""The compiled text core (rig._ctext) writes samples.csv and bus.log byte for byte as the Python reference.

Both cores run in the same process, each asked for by name (core="compiled" / core="python"), over values
chosen to break a shortest-digits or a .6f formatter: specials, signed zero, subnormals, the ends of the
fast path's range and of repr's fixed notation, powers of two (whose rounding interval is lopsided),
decimal ties, and doubles made of random bits.
"""

import os
import select
import signal
import struct

import can
import numpy as np
import pytest

from firmware_protocol import cores
from rig.experiment.trace import BusTrace
from rig.runlog import read_samples, textcore
from rig.runlog.export import write_csv
from rig.transport.message import frame as message_frame

needs_ctext = pytest.mark.skipif(not cores.built("text"),
                                 reason=f"rig._ctext not built: {cores.automatic('text')}")


def _adversarial() -> np.ndarray:
    special = [np.nan, np.inf, -np.inf, 0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308,
               2.225073858507201e-308, 1e-320, 1.7976931348623157e308, -1.7976931348623157e308,
               1e16, -1e16, 9999999999999998.0, 1e15, 123456789012345.6, 2.0**53, 2.0**53 + 2, 2.0**53 - 1,
               1e-7, 1e-4, 9.999999999999999e-5, 1e-5, 1e-14, 9.99999999999999e-15, 1.0000000000000002e-14,
               0.1, 0.2, 0.30000000000000004, 1 / 3, 2 / 3, 0.5, 1.5, 0.0078125, 5e-7, 1.0, -3.0, 42.0, 1e22]
    powers = [s * 2.0**e for e in range(-60, 60) for s in (1.0, -1.0)]  # lopsided intervals (m = 2^52)
    near = [np.nextafter(v, w) for v in (1e-14, 1e-4, 1e16, 1.0, 0.1) for w in (0.0, np.inf)]
    rng = np.random.default_rng(11)
    bits = rng.integers(0, 2**64, size=60_000, dtype=np.uint64).view(np.float64)  # every exponent
    scaled = rng.normal(size=60_000) * 10.0 ** rng.uniform(-16, 17, size=60_000)
    short = [round(v, int(d)) for v, d in zip(rng.normal(size=5_000) * 1e3, rng.integers(0, 9, 5_000),
                                              strict=True)]
    return np.concatenate([special, powers, near, bits, scaled, short]).astype(np.float64)


def _both(tmp_path, data: np.ndarray, names: list[str], **kw) -> tuple[bytes, bytes]:
    write_csv(tmp_path / "c.csv", names, data, core="compiled", **kw)
    write_csv(tmp_path / "p.csv", names, data, core="python", **kw)
    return (tmp_path / "c.csv").read_bytes(), (tmp_path / "p.csv").read_bytes()


@needs_ctext
def test_csv_is_byte_identical_over_adversarial_values(tmp_path):
    values = _adversarial()
    values = np.concatenate([values, np.zeros(-len(values) % 8)])
    data = values.reshape(-1, 8)
    compiled, python = _both(tmp_path, data, [f"c{i}" for i in range(8)])
    assert compiled == python
    back = read_samples(tmp_path / "c.csv")  # and it reads back to the same doubles (nan as nan)
    np.testing.assert_array_equal(np.column_stack(list(back.values())), data)


@needs_ctext
def test_integer_columns_and_units_are_byte_identical_and_read_back(tmp_path):
    """The cycle column as an integer and the header's units (issue 25 item 5), the compiled core as the
    reference: integral values (signed zero, the ends of 2^53) without ".0", any other as repr."""
    values = _adversarial()
    values = np.concatenate([values, np.arange(-5.0, 5.0), [2.0**53 - 1, -(2.0**53 - 1), 2.0**53, 1e300]])
    values = np.concatenate([values, np.zeros(-len(values) % 4)])
    data = values.reshape(-1, 4)
    names, units = ["cycle", "t", "tau1", "flag"], ["", "s", "N·m", ""]
    compiled, python = _both(tmp_path, data, names, units=units, int_cols=2)
    assert compiled == python
    lines = compiled.decode("utf-8").split("\n")
    assert lines[0] == "cycle,t [s],tau1 [N·m],flag"
    back = read_samples(tmp_path / "c.csv")
    assert list(back) == names  # keyed by name, the unit dropped
    np.testing.assert_array_equal(np.column_stack(list(back.values())), data)
    rows = [line.split(",") for line in lines[1:-1]]
    for row, want in zip(rows, data.tolist(), strict=True):
        for cell, v in zip(row[:2], want[:2], strict=True):
            integral = abs(v) < 2.0**53 and v == int(v)
            assert (cell == str(int(v))) if integral else (cell == repr(v))


@needs_ctext
@pytest.mark.parametrize("shape", [(0, 80), (1, 1), (5, 1), (3, 0), (4001, 3)], ids=str)
def test_csv_edge_shapes_are_byte_identical(tmp_path, shape):
    rng = np.random.default_rng(3)
    data = rng.normal(size=shape)
    compiled, python = _both(tmp_path, data, [f"x{i}" for i in range(shape[1])])
    assert compiled == python


@needs_ctext
def test_csv_of_a_non_float_table_falls_back_to_the_reference(tmp_path):
    data = np.arange(6).reshape(3, 2)  # ints: repr(int) has no ".0"; the C writes floats only
    compiled, python = _both(tmp_path, data, ["a", "b"])
    assert compiled == python == b"a,b\n0,1\n2,3\n4,5\n"


@needs_ctext
def test_fixed6_and_repr_agree_with_python_over_stamps_and_ties():
    ctext = textcore.module("compiled")
    rng = np.random.default_rng(5)
    stamps = np.concatenate([
        1.79e9 + rng.uniform(0, 1e6, 20_000),  # wall-clock stamps, as the transports give them
        rng.uniform(-5, 5, 20_000),
        (np.arange(-2000, 2000) + 0.5) / 1e6,  # decimal ties, as close as binary gets to them
        np.arange(-512, 512) / 128.0,  # exact binary ties at the 7th decimal: 0.0078125 rounds to even
        [0.0, -0.0, -1e-9, 1e-300, 2.0**53 - 1, 2.0**53, 1e300, np.inf, -np.inf, np.nan],
    ])
    for t in stamps.tolist():
        assert ctext.fmt_fixed6(t) == f"{t:.6f}", repr(t)
    for x in _adversarial()[:2_000].tolist():
        assert ctext.fmt_repr(x) == repr(x)


def _frames() -> list[can.Message]:
    """Every kind of frame a trace meets: rx and tx, 0, 8 and 64 bytes (FD), error frames, odd channels."""
    stamps = [1789000000.0000005, 1789000000.0078125, 0.0000005, 0.0078125, 12.3456785, 0.0, 1e-7,
              1789000123.999999, 1789000123.9999996]
    out = []
    frame = message_frame
    for i, t in enumerate(stamps):
        out.append(frame(0x080, b"", timestamp=t, channel="uarm-sim", is_rx=False))
        out.append(frame(0x181 + i % 3, bytes(range(i, i + 8)), timestamp=t, channel="uarm-sim"))
        out.append(frame(0x7FF, bytes(range(64)), timestamp=t, channel="vcan0", is_fd=True))
        out.append(can.Message(timestamp=t, arbitration_id=0x100, data=bytes([0xAB, 0xCD]),
                               is_extended_id=False, is_rx=False, channel="my bus"))
        out.append(can.Message(timestamp=t, is_error_frame=True, channel=None))
    return out


def _trace(path, core: str, frames: list[can.Message], commit_every: int) -> bytes:
    with BusTrace(path, core=core) as trace:
        for n, msg in enumerate(frames, start=1):
            trace(msg)
            if n % commit_every == 0:
                trace.commit()
    return path.read_bytes()


@needs_ctext
@pytest.mark.parametrize("commit_every", [1, 7, 10_000])
def test_trace_lines_are_byte_identical(tmp_path, commit_every):
    frames = _frames()
    compiled = _trace(tmp_path / "c.log", "compiled", frames, commit_every)
    python = _trace(tmp_path / "p.log", "python", frames, commit_every)
    assert compiled == python
    assert compiled.count(b"\n") == len(frames)


@needs_ctext
def test_stock_log_reader_reads_the_compiled_trace(tmp_path):
    frames = [m for m in _frames() if not m.is_fd]  # candump -L writes FD frames as id##flags: not ours
    _trace(tmp_path / "c.log", "compiled", frames, 7)
    back = list(can.LogReader(str(tmp_path / "c.log")))
    assert len(back) == len(frames)
    for sent, read in zip(frames, back, strict=True):
        assert read.is_error_frame == sent.is_error_frame
        # the text rounds to 6 decimals (half of 1e-6 off at most); the reader's float of it is then within
        # half an ulp of 1.79e9 < 2^31 (2^-23)
        assert read.timestamp == pytest.approx(sent.timestamp, abs=5e-7 + 2.0**-23)
        if not sent.is_error_frame:
            assert (read.arbitration_id, bytes(read.data), read.is_rx) == (
                sent.arbitration_id, bytes(sent.data), sent.is_rx)


@needs_ctext
def test_compiled_trace_writes_when_full_and_refuses_after_close(tmp_path):
    frame = _frames()[1]
    trace = BusTrace(tmp_path / "c.log", core="compiled")
    for _ in range(BusTrace.FLUSH_EVERY):
        trace(frame)
    assert (tmp_path / "c.log").read_bytes().count(b"\n") == BusTrace.FLUSH_EVERY  # no commit needed
    trace.close()
    trace.close()  # twice is fine, as the reference
    with pytest.raises(ValueError, match="closed"):
        trace(frame)


def test_the_registry_forces_the_python_reference(tmp_path):
    with cores.forcing("python", "text"):
        assert textcore.module() is None and cores.automatic("text").startswith("python")
        assert type(BusTrace(tmp_path / "t.log")) is BusTrace
    assert (textcore.module() is None) == (cores.FORCED or not cores.built("text"))


def test_a_killed_writer_loses_no_committed_line(tmp_path):
    """What commit() handed to the kernel is in the file after a SIGKILL, for both cores."""
    frames = _frames()
    for core in ("python", "compiled") if cores.built("text") else ("python",):
        path = tmp_path / f"{core}.log"
        ready_r, ready_w = os.pipe()
        hold_r, hold_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the writer: commit, say so, then wait to be killed with a line not committed
            try:
                trace = BusTrace(path, core=core)
                for msg in frames:
                    trace(msg)
                trace.commit()
                trace(frames[0])
                os.write(ready_w, b"x")
                os.read(hold_r, 1)
            finally:
                os._exit(0)
        try:
            ready, _, _ = select.select([ready_r], [], [], 30.0)
            assert ready, f"{core}: the writer did not commit within 30 s"
        finally:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            for fd in (ready_r, ready_w, hold_r, hold_w):
                os.close(fd)
        assert path.read_bytes().count(b"\n") == len(frames), core


@needs_ctext
def test_record_rows_are_the_same_bytes_from_both_cores(tmp_path):
    """store_row (C) and the two struct pack_into (Python) leave the same file: every value converted as
    struct's "d" converts it (floats, ints, bools, numpy scalars), NaN payloads and -0.0 kept."""
    from rig.runlog.record import Column, RecordWriter, read_record

    bits = _adversarial()[:3 * 4000].reshape(-1, 3)
    rows = [list(r) for r in bits.tolist()]
    rows += [[1, True, np.float64(0.25)], [-0.0, False, np.int64(-7)], [2**60, np.float32(0.1), 3]]
    cols = [Column("a", ""), Column("b", ""), Column("c", "")]
    files = {}
    for core in ("compiled", "python"):
        path = files[core] = tmp_path / f"{core}.bin"
        with RecordWriter(path, cols, core=core, rows_hint=len(rows) + 5) as w:
            for r in rows:
                w.append(r)
            live = path.read_bytes()  # the mapping as a reader sees it while the run goes on
        assert read_record(path).data.shape == (len(rows), 3)
        files[core] = (live, path.read_bytes())
    assert files["compiled"] == files["python"]


@pytest.mark.parametrize("core", [pytest.param("compiled", marks=needs_ctext), "python"])
def test_a_row_with_a_value_that_is_no_number_is_not_stored(tmp_path, core):
    """Every value is converted before any is stored: the bad row leaves no trace, the next one takes its
    place, and the file reads back as the good rows only."""
    from rig.runlog.record import Column, RecordWriter, read_record

    path = tmp_path / "r.bin"
    cols = [Column("a", ""), Column("b", "")]
    with RecordWriter(path, cols, core=core) as w:
        w.append([1.0, 2.0])
        with pytest.raises((TypeError, struct.error), match="not a float|must be real number"):
            w.append([3.0, "four"])
        assert w.rows == 1
        w.append([5.0, 6.0])
    np.testing.assert_array_equal(read_record(path).data, [[1.0, 2.0], [5.0, 6.0]])


@needs_ctext
def test_store_row_refuses_a_row_that_does_not_fit_its_buffer():
    buf = bytearray(8 * 3)
    with pytest.raises(ValueError, match="do not fit"):
        textcore.module("compiled").store_row(buf, 8, [1.0, 2.0], 7)  # 24 bytes from offset 8
    assert buf == bytearray(8 * 3)
    textcore.module("compiled").store_row(buf, 0, [1.0, 2.0], 7)
    assert bytes(buf[16:]) == (7).to_bytes(8, "little")

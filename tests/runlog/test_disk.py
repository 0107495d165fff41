"""A full disk on real small file systems (tmpfs, ext4 on a loop device): the run refuses up front what
cannot fit, a disk that fills mid-run stops it in the safe state with every completed cycle readable and
stop.json written, and no file is left cut in the middle of a line or holding room it took."""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import can
import numpy as np
import pytest

from firmware_protocol.codec import NmtCommand, decode
from rig.experiment.row import columns
from rig.experiment.trace import BusTrace
from rig.loading import load_config
from rig.runlog import space
from rig.runlog.record import Column, RecordError, RecordFollower, RecordWriter, read_record
from rig.runlog.space import DiskFull

from .conftest import fill, free_bytes

RIG = [sys.executable, "-c", "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"]
RUN_TIMEOUT_S = 600  # bound on a whole paced run of a few seconds beside CPU hogs: never reached when well
ROWS_BEFORE_FILL = 200  # the run is well into its loop (0.2 s paced) when the disk fills
# free space after a refused or failed reservation: back to what it was, within a few blocks of metadata
# (the record's header block, a directory block, ext4's extent blocks)
SLACK_BYTES = 64 << 10
CORES = ["python", "compiled"]


def _frame(k: int) -> can.Message:
    return can.Message(arbitration_id=0x100, data=bytes([k & 255] * 7), timestamp=1e9 + k * 1e-3,
                       channel="can0", is_extended_id=False, is_rx=False)


def _whole_lines(path: Path) -> list[can.Message]:
    raw = path.read_bytes()
    assert raw == b"" or raw.endswith(b"\n"), f"{path} ends mid-line: {raw[-60:]!r}"
    return list(can.LogReader(str(path)))


def _safe_tail(frames: list[can.Message]) -> bool:
    """The host's last three frames: zero torque on every slot, brake_on and disable to every node."""
    sent = [m for m in frames if not m.is_rx][-3:]
    if len(sent) != 3:
        return False
    torque, brake, disable = (decode(m.arbitration_id, bytes(m.data)) for m in sent)
    return (type(torque).__name__ == "TORQUE_CMD"
            and all(v == 0.0 for k, v in torque._asdict().items() if k.startswith("torque_"))
            and (brake.command, brake.target_node) == (NmtCommand.BRAKE_ON, 0)
            and (disable.command, disable.target_node) == (NmtCommand.DISABLE, 0))


# -- the record ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["tmpfs", "ext4"])
def test_a_record_too_big_for_the_disk_is_refused_and_gives_back_what_it_took(small_fs, kind):
    where = small_fs(kind, 16)
    before = free_bytes(where)
    cols = [Column(f"c{i}", "") for i in range(10)]
    with pytest.raises(RecordError, match="no room on the disk"):
        RecordWriter(where / "samples.bin", cols, rows_hint=1_000_000)  # 88 MB on a 16 MB disk
    assert free_bytes(where) >= before - SLACK_BYTES  # ext4 kept what it allocated before this fix
    assert (where / "samples.bin").stat().st_size < 4096  # the header alone


@pytest.mark.parametrize("kind", ["tmpfs", "ext4"])
def test_a_record_that_cannot_grow_keeps_every_row_and_the_disk_as_it_was(small_fs, kind):
    where = small_fs(kind, 8)
    cols = [Column(f"c{i}", "") for i in range(10)]
    writer = RecordWriter(where / "samples.bin", cols, rows_hint=1024)
    fill(where)
    before = free_bytes(where)
    rows = 0
    with pytest.raises(RecordError, match="no room on the disk"):
        for rows in range(100_000):  # the reserve doubles each time: it fails long before the end
            writer.append([float(rows)] * 10)
    assert free_bytes(where) >= before - SLACK_BYTES
    writer.close()
    rec = read_record(where / "samples.bin")
    assert len(rec.data) == rows >= 1024
    np.testing.assert_array_equal(rec.data[:, 0], np.arange(rows))


# -- the trace -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("core", CORES)
def test_a_trace_on_a_full_disk_without_a_stop_room_keeps_whole_lines_only(small_fs, core):
    where = small_fs("tmpfs", 1)
    path = where / "bus.log"
    trace = BusTrace(path, core=core)
    fill(where)
    with pytest.raises(DiskFull, match="whole lines"):
        for k in range(100_000):
            trace(_frame(k))
            trace.commit()
    size = path.stat().st_size
    for k in range(10):  # after the failure: nothing more is written, nothing raises
        trace(_frame(k))
        trace.commit()
    trace.close()
    assert path.stat().st_size == size
    frames = _whole_lines(path)
    assert [m.timestamp for m in frames] == pytest.approx([1e9 + k * 1e-3 for k in range(len(frames))],
                                                          abs=1e-6)


@pytest.mark.parametrize("core", CORES)
def test_a_trace_on_a_full_disk_finishes_into_its_stop_room_and_traces_the_stop(small_fs, core):
    where = small_fs("tmpfs", 1)
    path = where / "bus.log"
    space.reserve(path, space.STOP_ROOM)
    trace = BusTrace(path, core=core)
    fill(where)
    with pytest.raises(DiskFull, match="stop room"):
        for k in range(100_000):
            for _ in range(7):  # a cycle's frames, committed together
                trace(_frame(k))
            trace.commit()
    stop = [can.Message(arbitration_id=0x000, data=bytes([3, 0]), timestamp=2e9, is_rx=False),
            can.Message(arbitration_id=0x000, data=bytes([2, 0]), timestamp=2e9 + 1e-6, is_rx=False)]
    for m in stop:
        trace(m)
    trace.close()
    frames = _whole_lines(path)
    assert len(frames) == 7 * (k + 1) + 2  # every committed cycle and the one that failed, then the stop
    assert [bytes(m.data) for m in frames[-2:]] == [b"\x03\x00", b"\x02\x00"]
    assert not space.reserve_path(path).exists()


@pytest.mark.parametrize("core", CORES)
def test_a_trace_gives_back_the_room_it_did_not_use(small_fs, core):
    where = small_fs("tmpfs", 8)
    before = free_bytes(where)
    path = where / "bus.log"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o644)
    space._keep_size(fd, 4 << 20, path)
    os.close(fd)
    assert free_bytes(where) <= before - (4 << 20)  # the room is taken while the run runs
    with BusTrace(path, core=core) as trace:
        trace(_frame(0))
        trace.commit()
    assert free_bytes(where) >= before - SLACK_BYTES
    assert len(_whole_lines(path)) == 1


# -- whole runs ----------------------------------------------------------------------------------------

def _rig(*args: str, cwd: Path, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([*RIG, *args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kw)


def _only_folder(base: Path) -> Path:
    folders = [p for p in base.iterdir() if p.is_dir()]
    assert len(folders) == 1, folders
    return folders[0]


def _wait_rows(base: Path, proc: subprocess.Popen, rows: int) -> Path:
    """The run's folder once its record holds `rows` committed rows (a state, not a time)."""
    end = time.monotonic() + RUN_TIMEOUT_S
    follower = None
    seen = 0
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        if follower is None and base.is_dir() and any(p.is_dir() for p in base.iterdir()):
            follower = RecordFollower(_only_folder(base) / "samples.bin")
        if follower is not None:
            seen += len(follower.poll())
            if seen >= rows:
                return _only_folder(base)
        time.sleep(0.01)
    raise AssertionError(f"the run did not reach {rows} rows within {RUN_TIMEOUT_S} s")


@pytest.mark.parametrize(("kind", "mb", "duration"), [("tmpfs", 3, None), ("ext4", 16, "1000")])
def test_a_run_that_cannot_fit_is_refused_in_one_line_and_leaves_nothing(small_fs, tmp_path, kind, mb,
                                                                         duration):
    where = small_fs(kind, mb)
    before = free_bytes(where)
    args = ["run", "--out", str(where / "runs")] + (["--duration", duration] if duration else [])
    proc = _rig(*args, cwd=tmp_path)
    out, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 2, err
    assert len(err.strip().splitlines()) == 1 and "no room for the run" in err and "Traceback" not in err
    assert not any((where / "runs").iterdir())  # no run folder
    assert free_bytes(where) >= before - SLACK_BYTES


def test_a_duration_beyond_a_day_is_refused_before_any_folder(tmp_path):
    proc = _rig("run", "--duration", "1e308", "--out", str(tmp_path / "runs"), cwd=tmp_path)
    out, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 2
    assert "--duration" in err and "86400" in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_the_api_refuses_a_duration_beyond_a_day_and_removes_its_folder(tmp_path):
    from rig.errors import RigError
    from rig.experiment.runner import run_experiment

    with pytest.raises(RigError, match="duration"):
        run_experiment(load_config(), out=tmp_path / "runs", duration=1e308)
    assert list((tmp_path / "runs").iterdir()) == []


def test_the_claim_bounds_what_a_run_writes(tmp_path):
    """The pre-flight's bounds hold for a real run's files (they are upper bounds, not estimates)."""
    from rig.experiment.runner import run_experiment

    cfg = load_config()
    result = run_experiment(cfg, out=tmp_path, duration=0.5)
    need = space.needs(cfg, result.cycles)
    for name in ("samples.bin", "bus.log", "samples.csv", "samples.mat", "stop.json", "meta.yaml",
                 "metrics.json"):
        assert (result.folder / name).stat().st_size <= need.files[name], name
    assert not list(result.folder.glob(".reserve-*"))  # every room not used is given back
    assert len(columns(cfg.n_joints)) > 0


def _punch_beyond_end(path: Path) -> None:
    """Free bus.log's room past its end, as a trace that outgrew its reservation would find it."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.fallocate.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64)
    fd = os.open(path, os.O_WRONLY)
    try:
        at = (os.fstat(fd).st_size + (64 << 10)) // 4096 * 4096 + 4096  # past what the writer may append
        assert libc.fallocate(fd, 0x03, at, 1 << 40) == 0, os.strerror(ctypes.get_errno())  # PUNCH|KEEP
    finally:
        os.close(fd)


@pytest.mark.parametrize("kind", ["tmpfs", "ext4"])
def test_a_disk_filled_mid_run_by_another_writer_takes_nothing_the_run_reserved(small_fs, tmp_path, kind):
    where = small_fs(kind, 32)
    base = where / "runs"
    proc = _rig("run", "--pace", "--duration", "3", "--out", str(base), cwd=tmp_path)
    folder = _wait_rows(base, proc, ROWS_BEFORE_FILL)
    fill(where)
    out, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    stop = json.loads((folder / "stop.json").read_text())
    assert stop["ok"] is True
    rows = len(read_record(folder / "samples.bin").data)
    assert rows == 3001 == len((folder / "samples.csv").read_text().splitlines()) - 1
    assert _safe_tail(_whole_lines(folder / "bus.log"))
    assert (folder / "metrics.json").is_file() and (folder / "samples.mat").is_file()
    assert not list(folder.glob(".reserve-*"))


def test_a_trace_that_outgrows_its_room_on_a_full_disk_stops_the_run_safely(small_fs, tmp_path):
    """tmpfs only: ext4 ignores a hole punched past a file's end, and truncating from outside would race
    the writer's appends; the ext4 side of the trace's room is in the reserve tests above."""
    where = small_fs("tmpfs", 40)
    base = where / "runs"
    proc = _rig("run", "--pace", "--duration", "5", "--out", str(base), cwd=tmp_path)
    folder = _wait_rows(base, proc, ROWS_BEFORE_FILL)
    _punch_beyond_end(folder / "bus.log")
    fill(where)
    out, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 1, err
    assert "Traceback" not in err and "disk is full" in err and len(err.strip().splitlines()) == 1
    stop = json.loads((folder / "stop.json").read_text())
    assert stop["ok"] is False and "disk is full" in stop["reason"]
    rows = read_record(folder / "samples.bin").data
    assert ROWS_BEFORE_FILL <= len(rows) < 5001
    assert stop["cycle"] == len(rows)  # the cycle that found the disk full is not recorded
    assert len((folder / "samples.csv").read_text().splitlines()) - 1 == len(rows)
    assert _safe_tail(_whole_lines(folder / "bus.log"))

"""Room on the disk for a run, claimed before anything moves.

`claim(folder, cfg, duration_s)` is the run's pre-flight: it bounds from above what the run will write
(the record exactly, bus.log, samples.csv and samples.mat by the longest text a value can take, the small
files by a fixed allowance), refuses in one line when the file system has less room than that plus a
margin, and reserves the room of the files written at the end under hidden names
(`.reserve-stop.json`, ...): `write_bytes` later writes a file into its reserve in place and renames it,
so stop.json and the rest land even when something else has filled the disk meanwhile. bus.log's room
is allocated beyond its end (FALLOC_FL_KEEP_SIZE) so its appends need no new blocks, BusTrace.close gives
back what was not used, and a stop room beside it (STOP_ROOM) takes the safe stop's frames should the
trace outgrow its room on a full disk. The record reserves its own rows (RecordWriter's rows_hint).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import math
import os
from dataclasses import dataclass
from pathlib import Path

from rig.config import RigConfig
from rig.errors import RigError

DURATION_MAX_S = 86_400.0  # one day: a soak test's length; at 1 kHz its record alone is ~49 GB
MARGIN_BYTES = 1 << 20  # file-system metadata, block rounding of a dozen files, the catalogue
MARGIN_RATIO = 1.1
# The longest repr of a float64 ("-2.2250738585072014e-308") is 24 characters, and one separator follows.
CSV_VALUE_BYTES = 25
# A candump -L line: "(" + seconds with 6 decimals (< 20 characters until year 2286) + ") " + channel
# + " " + an 8-digit extended id + "#" + 8 data bytes in hex + " T\n".
LINE_BYTES = 1 + 20 + 2 + 1 + 9 + 16 + 3
START_STOP_LINES = 4096  # configure, activate and the safe stop: a few dozen frames in practice
RESERVED = {  # files written at the end (and meta.yaml at the start), with a fixed allowance
    "stop.json": 16 << 10,
    "traceback.txt": 64 << 10,
    "metrics.json": 64 << 10,
    "meta.yaml": 64 << 10,
}
STOP_ROOM = 64 << 10  # bus.log's room beside it: a commit that finds the disk full finishes into it
_KEEP_SIZE = 0x01  # FALLOC_FL_KEEP_SIZE (linux/falloc.h)


class DiskFull(RigError):
    """The file system has no room for what a run must write; names the file and the bytes."""


@dataclass(frozen=True)
class Needs:
    """Upper bounds of the bytes a run writes, per file."""

    files: dict[str, int]

    @property
    def total(self) -> int:
        return sum(self.files.values())

    def required(self) -> int:
        return int(self.total * MARGIN_RATIO) + MARGIN_BYTES


def cycles(cfg: RigConfig, duration_s: float) -> int:
    """The run's cycles for `duration_s`; a duration that is not in (0, DURATION_MAX_S] is refused."""
    if not (math.isfinite(duration_s) and 0 < duration_s <= DURATION_MAX_S):
        raise RigError(f"duration {duration_s} s: expected a number of seconds in (0, {DURATION_MAX_S:g}]")
    return int(round(duration_s * cfg.timing.rate_hz)) + 1


def needs(cfg: RigConfig, n_cycles: int) -> Needs:
    """What a run of n_cycles writes, bounded from above (see the module's constants for the argument)."""
    from rig.experiment.row import columns
    from rig.hal.layout import DAQ_MESSAGES

    cols = columns(cfg.n_joints)
    width = len(cols)
    header = 4096 + 64 * width  # the record's JSON header, and each file's column names
    # a cycle's frames: SYNC, the torque command, a status per joint, the DAQ's; doubled for heartbeats,
    # emergencies and a fault that duplicates frames
    frames = 2 * (2 + cfg.n_joints + len(DAQ_MESSAGES))
    # the channel as a frame names it: the configured one, or the in-process bus's (~25 characters)
    line = LINE_BYTES + max(len(cfg.bus.can.channel), len(cfg.bus.serial.url), 32)
    files = {
        "samples.bin": header + n_cycles * (8 * width + 8),
        "bus.log": (n_cycles * frames + START_STOP_LINES) * line + STOP_ROOM,
        "samples.csv": header + n_cycles * width * CSV_VALUE_BYTES,
        "samples.mat": header + 256 * width + n_cycles * width * 8,
        **RESERVED,
    }
    chosen = {"samples.csv": "csv", "samples.mat": "mat", "bus.log": "trace"}  # the rest: always
    return Needs({k: v for k, v in files.items() if chosen.get(k, "always") in ("always", *cfg.run.outputs)})


def free_bytes(path: Path) -> int:
    """Bytes an unprivileged writer may still use on path's file system (its nearest existing folder)."""
    path = Path(path).absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def check(base: str | Path, cfg: RigConfig, duration_s: float, *, on: str | Path | None = None) -> Needs:
    """Refuse (DiskFull, one line) a run whose files would not fit under base with the margin; `on`: the
    folder whose file system counts, when base is only the name to give."""
    n = cycles(cfg, duration_s)
    need = needs(cfg, n)
    free = free_bytes(Path(on if on is not None else base))
    if free < need.required():
        big = max(need.files, key=need.files.__getitem__)
        raise DiskFull(f"no room for the run under {base}: {duration_s:g} s ({n} cycles) needs up to "
                       f"{_mb(need.required())} with the margin ({big} up to {_mb(need.files[big])}), "
                       f"the file system has {_mb(free)} free")
    return need


def claim(folder: Path, cfg: RigConfig, duration_s: float) -> Needs:
    """The pre-flight of a run whose folder was just made: check, then reserve. A refused run's folder is
    removed again when it is empty, so nothing is left behind."""
    folder = Path(folder)
    try:
        need = check(folder.parent, cfg, duration_s, on=folder)
        for name, size in RESERVED.items():
            reserve(folder / name, size)
        for name in ("samples.csv", "samples.mat"):
            if name in need.files:  # a chosen output (run.outputs)
                reserve(folder / name, need.files[name])
        trace = folder / "bus.log"
        if "bus.log" in need.files:
            reserve(trace, STOP_ROOM)
            with contextlib.suppress(FileNotFoundError):
                trace.unlink()  # a reused folder's old trace: its blocks are given back first
            fd = os.open(trace, os.O_WRONLY | os.O_CREAT, 0o644)
            try:
                _keep_size(fd, need.files["bus.log"] - STOP_ROOM, trace)
            finally:
                os.close(fd)
    except RigError:
        release(folder)
        with contextlib.suppress(OSError):
            (folder / "bus.log").unlink()
        with contextlib.suppress(OSError):  # a reused folder with other files stays
            folder.rmdir()
        raise
    return need


def reserve_path(path: Path) -> Path:
    return path.with_name(f".reserve-{path.name}")


def reserve(path: Path, size: int) -> None:
    """Allocate `size` bytes for `path` under its reserve name; DiskFull (nothing kept) if they do not fit."""
    res = reserve_path(path)
    fd = os.open(res, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        _keep_size(fd, size, path)
    except DiskFull:
        os.close(fd)
        res.unlink()
        raise
    os.close(fd)


def release(folder: Path) -> None:
    """Remove every reserve left in folder (a run that stopped before writing its end files)."""
    for res in Path(folder).glob(".reserve-*"):
        with contextlib.suppress(OSError):
            res.unlink()


def write_bytes(path: Path, data: bytes) -> None:
    """path's whole content: written into its reserve in place (no new blocks needed) and renamed over
    path, so a reader never sees half a file; without a reserve, a file written whole or not at all. A
    full disk is DiskFull naming the file, with nothing half-written left behind."""
    path = Path(path)
    res = reserve_path(path)
    tmp = res if res.exists() else path.with_name(f".partial-{path.name}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.ftruncate(fd, len(data))  # the rest of the reserve goes
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:
        if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            raise
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise DiskFull(f"{path}: no room on the disk for its {len(data)} bytes: {exc.strerror}") from None


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def _mb(n: int) -> str:
    return f"{n / 1e6:.1f} MB"


_libc: ctypes.CDLL | None = None


def _keep_size(fd: int, size: int, name: Path) -> None:
    """Allocate `size` bytes of fd beyond its end without changing its size (Linux fallocate); where the
    file system has no fallocate, nothing is reserved (the check above still held). A reservation that
    fails part-way is given back: ext4 keeps what it allocated."""
    global _libc
    if size <= 0:
        return
    if _libc is None:
        try:
            _libc = ctypes.CDLL(None, use_errno=True)
            _libc.fallocate.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64)
        except (OSError, AttributeError):
            return
    if _libc.fallocate(fd, _KEEP_SIZE, 0, size) == 0:
        return
    err = ctypes.get_errno()
    os.ftruncate(fd, os.fstat(fd).st_size)  # blocks past the end go back
    if err in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        raise DiskFull(f"{name}: no room on the disk to reserve {_mb(size)}: {os.strerror(err)}")
    # EOPNOTSUPP and the like: this file system reserves nothing ahead

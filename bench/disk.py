"""The disk cases of the safety section, as counts: real `rig run` processes on real small file systems.

    .venv/bin/python bench/disk.py [--repeat 3]

Needs root (it mounts a tmpfs and an ext4 image on a loop device; ext4's posix_fallocate fails part-way
and keeps what it allocated). Cases, each `--repeat` times on each file system:
- refused: a run whose files cannot fit (3 MB tmpfs; 16 MB ext4 with --duration 1000): refused in one
  line before any folder, the disk as free as before;
- filled: another writer fills the disk mid-run (a paced 3 s run, 32 MB): the run completes on what it
  reserved, with every end file;
- outgrown (tmpfs): the trace outgrows its room on a full disk: the run stops in the safe state with
  stop.json naming the full disk, every completed cycle readable.
A run's end is judged by the last three frames its bus.log says it sent (zero torque, brake_on,
disable), stop.json, and stderr without a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import machine
from signals import is_safe_end, last_sent

from rig.runlog.record import RecordFollower, read_record

CODE = "from rig.cli import entry; entry()"  # as the console script runs
WAIT_S = 600.0  # bound on one paced run of a few seconds, beside other work
ROWS_BEFORE = 200  # the run is well into its loop (0.2 s paced) when the disk fills
SLACK = 64 << 10  # what the file system's own bookkeeping may take between two looks


def _sh(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)


@contextlib.contextmanager
def mounted(kind: str, mb: int, root: Path) -> Iterator[Path]:
    where = Path(tempfile.mkdtemp(dir=root, prefix=f"{kind}-"))
    if kind == "tmpfs":
        done = _sh(["mount", "-t", "tmpfs", "-o", f"size={mb}m", "tmpfs", str(where)])
    else:
        image = where.with_suffix(".img")
        with open(image, "wb") as f:
            f.truncate(mb << 20)
        made = _sh(["mkfs.ext4", "-q", "-F", str(image)])
        if made.returncode:
            raise SystemExit(f"mkfs.ext4: {made.stderr.strip()}")
        done = _sh(["mount", "-o", "loop", str(image), str(where)])
    if done.returncode:
        raise SystemExit(f"cannot mount a {mb} MB {kind}: {done.stderr.strip()}")
    try:
        yield where
    finally:
        _sh(["umount", "-l", str(where)])


def free(path: Path) -> int:
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def fill(path: Path) -> None:
    """Write one file until the file system says ENOSPC."""
    fd = os.open(path / "filler", os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        for size in (64 << 10, 4096, 512, 1):
            with contextlib.suppress(OSError):
                while os.write(fd, b"\xa5" * size):
                    pass
    finally:
        os.close(fd)


def punch_beyond_end(path: Path) -> None:
    """Free bus.log's room past its end, as a trace that outgrew its reservation finds it (tmpfs)."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.fallocate.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64)
    fd = os.open(path, os.O_WRONLY)
    try:
        at = (os.fstat(fd).st_size + (64 << 10)) // 4096 * 4096 + 4096
        if libc.fallocate(fd, 0x03, at, 1 << 40) != 0:  # PUNCH_HOLE | KEEP_SIZE
            raise SystemExit(f"fallocate: {os.strerror(ctypes.get_errno())}")
    finally:
        os.close(fd)


def start(out: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", CODE, "run", "--out", str(out), *args], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)


def wait_rows(base: Path, proc: subprocess.Popen) -> Path:
    """The run's folder once its record holds ROWS_BEFORE rows (a state, not a time)."""
    end, follower, seen = time.monotonic() + WAIT_S, None, 0
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise SystemExit(f"the run ended early: {proc.communicate()[1][-400:]}")
        folders = [p for p in base.iterdir() if p.is_dir()] if base.is_dir() else []
        if follower is None and folders and (folders[0] / "samples.bin").exists():
            follower = RecordFollower(folders[0] / "samples.bin")
        if follower is not None:
            seen += len(follower.poll())
            if seen >= ROWS_BEFORE:
                return folders[0]
        time.sleep(0.01)
    proc.kill()
    raise SystemExit(f"no {ROWS_BEFORE} rows within {WAIT_S} s")


def refused(kind: str, root: Path) -> bool:
    mb, extra = (3, []) if kind == "tmpfs" else (16, ["--duration", "1000"])
    with mounted(kind, mb, root) as where:
        before = free(where)
        proc = start(where / "runs", *extra)
        _, err = proc.communicate(timeout=WAIT_S)
        left = list((where / "runs").iterdir()) if (where / "runs").exists() else []
        return (proc.returncode == 2 and len(err.strip().splitlines()) == 1 and "no room for the run" in err
                and not left and free(where) >= before - SLACK)


def filled(kind: str, root: Path) -> bool:
    with mounted(kind, 32, root) as where:
        proc = start(where / "runs", "--pace", "--duration", "3")
        folder = wait_rows(where / "runs", proc)
        fill(where)
        _, err = proc.communicate(timeout=WAIT_S)
        stop = json.loads((folder / "stop.json").read_text()) if (folder / "stop.json").exists() else {}
        ends = all((folder / f).is_file() for f in ("samples.csv", "samples.mat", "metrics.json"))
        return (proc.returncode == 0 and "Traceback" not in err and stop.get("ok") is True and ends
                and len(read_record(folder / "samples.bin").data) == 3001
                and is_safe_end(last_sent(folder / "bus.log")))


def outgrown(kind: str, root: Path) -> bool:
    with mounted(kind, 40, root) as where:
        proc = start(where / "runs", "--pace", "--duration", "5")
        folder = wait_rows(where / "runs", proc)
        punch_beyond_end(folder / "bus.log")
        fill(where)
        _, err = proc.communicate(timeout=WAIT_S)
        stop = json.loads((folder / "stop.json").read_text()) if (folder / "stop.json").exists() else {}
        rows = len(read_record(folder / "samples.bin").data)
        return (proc.returncode == 1 and "Traceback" not in err and "disk is full" in stop.get("reason", "")
                and stop.get("cycle") == rows >= ROWS_BEFORE and is_safe_end(last_sent(folder / "bus.log")))


CASES = {"refused": (refused, ("tmpfs", "ext4")), "filled": (filled, ("tmpfs", "ext4")),
         "outgrown": (outgrown, ("tmpfs",))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    if os.geteuid() != 0 or shutil.which("mkfs.ext4") is None:
        print("bench/disk.py: needs root and mkfs.ext4 (it mounts small file systems); nothing measured")
        return 0
    print(f"machine: {machine.line()}")
    total = good = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, (fn, kinds) in CASES.items():
            for kind in kinds:
                ok = sum(fn(kind, Path(tmp)) for _ in range(args.repeat))
                total, good = total + args.repeat, good + ok
                print(f"{name:9s} {kind:6s} {ok}/{args.repeat}")
    print(f"total     {good}/{total} as the safety section says (safe end, stop.json, no traceback)")
    return 0 if good == total else 1


if __name__ == "__main__":
    sys.exit(main())

"""Small real file systems for the full-disk tests: a tmpfs, and ext4 on a loop device (where posix_fallocate
fails part-way and keeps what it allocated). Each mounts under the test's tmp_path and skips, saying why,
where the machine does not let it (not root, no loop device, no mkfs.ext4)."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

MOUNT_TIMEOUT_S = 60  # mkfs and mount of a few MB take well under a second; generous for a loaded machine


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=MOUNT_TIMEOUT_S, check=False)


def free_bytes(path: Path) -> int:
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def fill(path: Path) -> int:
    """Fill path's file system with one file until it says ENOSPC; the bytes written."""
    chunk = b"\xa5" * (64 << 10)
    written = 0
    fd = os.open(path / "filler", os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        for size in (len(chunk), 4096, 512, 1):
            while True:
                try:
                    n = os.write(fd, chunk[:size])
                except OSError:
                    break
                if n == 0:
                    break
                written += n
    finally:
        os.close(fd)
    return written


@pytest.fixture
def small_fs(tmp_path: Path) -> Iterator[Callable[[str, int], Path]]:
    """small_fs(kind, megabytes) -> the mounted folder; kind "tmpfs" or "ext4"."""
    mounted: list[Path] = []

    def mount(kind: str, mb: int) -> Path:
        where = tmp_path / f"{kind}-{len(mounted)}"
        where.mkdir()
        if os.geteuid() != 0:
            pytest.skip("mounting a small file system needs root")
        if kind == "tmpfs":
            done = _run(["mount", "-t", "tmpfs", "-o", f"size={mb}m", "tmpfs", str(where)])
        elif kind == "ext4":
            if shutil.which("mkfs.ext4") is None:
                pytest.skip("no mkfs.ext4 on this machine")
            image = tmp_path / f"ext4-{len(mounted)}.img"
            with open(image, "wb") as f:
                f.truncate(mb << 20)
            made = _run(["mkfs.ext4", "-q", "-F", str(image)])
            if made.returncode:
                pytest.skip(f"mkfs.ext4 failed: {made.stderr.strip()}")
            done = _run(["mount", "-o", "loop", str(image), str(where)])
        else:
            raise ValueError(kind)
        if done.returncode:
            pytest.skip(f"cannot mount a {mb} MB {kind} here: {done.stderr.strip()}")
        mounted.append(where)
        return where

    yield mount
    for where in reversed(mounted):
        with contextlib.suppress(subprocess.TimeoutExpired):
            _run(["umount", "-l", str(where)])

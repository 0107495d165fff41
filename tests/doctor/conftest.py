"""`rig sim-serve` in a process of its own, for the checks that meet the simulated rig across processes."""

from __future__ import annotations

import copy
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from rig.config import DEFAULT_CONFIG

START_TIMEOUT_S = 60.0  # a bound on the server's start (Python and scipy imports), not a measured time


class SimServe:
    def __init__(self, *args: str) -> None:
        code = ("import argparse, sys; from rig.cli import sim_serve; p = argparse.ArgumentParser();"
                " sim_serve.add_arguments(p); sys.exit(sim_serve.run(p.parse_args(sys.argv[1:])))")
        self.proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
        fd, buf, end = self.proc.stdout.fileno(), b"", time.monotonic() + START_TIMEOUT_S
        while b"# running" not in buf:  # the state it prints once serving, bounded
            left = end - time.monotonic()
            if left <= 0 or self.proc.poll() is not None:
                self.stop()
                raise AssertionError(f"sim-serve did not start: {buf.decode()}")
            if select.select([fd], [], [], left)[0]:
                chunk = os.read(fd, 4096)
                buf += chunk
        text = buf.decode()
        body = [ln for ln in text.splitlines() if not ln.startswith(("#", "sim-serve", "connect"))]
        self.keys = yaml.safe_load("\n".join(body))

    def host_config(self, folder: Path, **timing: float) -> Path:
        """The default config with the bus keys the server printed (and any timing keys changed)."""
        data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
        data["bus"] = {**copy.deepcopy(data["bus"]), **self.keys["bus"]}
        data["timing"].update(timing)
        path = folder / "host.yaml"
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        return path

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.communicate()


@pytest.fixture
def sim_serve():
    started: list[SimServe] = []

    def start(*args: str) -> SimServe:
        server = SimServe(*args)
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()

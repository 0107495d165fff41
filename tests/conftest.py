"""Fixtures every test folder shares."""

from __future__ import annotations

import copy
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable

import pytest
import yaml

from rig.config import DEFAULT_CONFIG, ConfigError
from rig.loading import config_from_dict


@pytest.fixture
def raw() -> dict:
    """The default config as the plain mapping the YAML file holds."""
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


@pytest.fixture
def config_error(raw: dict) -> Callable[[Callable[[dict], object]], str]:
    """The ConfigError message for the default config changed by `mutate` (which must make it invalid)."""

    def error(mutate: Callable[[dict], object]) -> str:
        data = copy.deepcopy(raw)
        mutate(data)
        with pytest.raises(ConfigError) as info:
            config_from_dict(data, "test.yaml")
        return str(info.value)

    return error


class Server:
    """`rig sim-serve` in a process of its own; stop() sends SIGTERM and waits (bounded)."""

    # Through `rig`'s own main, or straight into the subcommand's module: main builds every subcommand's
    # parser, importing all of them (seconds of scipy), which one test pays to cover the registration.
    CLI = "import sys; from rig.cli import main; sys.exit(main(['sim-serve', *sys.argv[1:]]))"
    DIRECT = (
        "import argparse, sys; from rig.cli import sim_serve; p = argparse.ArgumentParser();"
        " sim_serve.add_arguments(p); sys.exit(sim_serve.run(p.parse_args(sys.argv[1:])))"
    )

    def __init__(self, *args: str, via_cli: bool = False, timeout: float = 20.0) -> None:
        cmd = [sys.executable, "-c", self.CLI if via_cli else self.DIRECT, *args]
        events = "--stdin-events" in args  # a pipe to send simulation events on (event())
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.PIPE if events else subprocess.DEVNULL)
        self.lines: list[str] = []
        self._buf = b""
        self.where = self._read_until("connect: ", timeout).removeprefix("connect: ")
        self._read_until("# running", timeout)
        block = self.lines[self.lines.index("# bus keys for a rig config:") + 1 : -1]
        self.config_text = "\n".join(block)  # the bus keys, as a user would paste them

    def event(self, line: str, answer: str, timeout: float = 10.0) -> str:
        """Send one simulation event (--stdin-events) and wait for the line starting with `answer`."""
        self.proc.stdin.write(line.encode() + b"\n")
        self.proc.stdin.flush()
        return self._read_until(answer, timeout)

    def _read_until(self, prefix: str, timeout: float) -> str:
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while True:
            while b"\n" in self._buf:
                line, self._buf = self._buf.split(b"\n", 1)
                self.lines.append(line.decode())
                if line.decode().startswith(prefix):
                    return line.decode()
            left = deadline - time.monotonic()
            if left <= 0 or self.proc.poll() is not None:
                err = self.proc.stderr.read().decode() if self.proc.poll() is not None else ""
                said = f"{self.lines} {err}"
                raise AssertionError(f"sim-serve printed no {prefix!r} line in {timeout} s: {said}")
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                self._buf += os.read(fd, 4096)

    def stop(self, timeout: float = 10.0, sig: int = signal.SIGTERM) -> tuple[int, str, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate(timeout=timeout)
            raise AssertionError(f"sim-serve did not stop within {timeout} s of SIGTERM") from None
        return self.proc.returncode, out.decode(), err.decode()


@pytest.fixture
def sim_server():
    """sim_server("--attach", "slcan", ...) -> a running Server; stopped (and checked) at teardown."""
    started: list[Server] = []

    def start(*args: str, via_cli: bool = False) -> Server:
        server = Server(*args, via_cli=via_cli)
        started.append(server)
        return server

    yield start
    for server in started:
        if server.proc.poll() is None:
            server.stop()

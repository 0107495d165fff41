"""A scripted host for the simulated nodes: it speaks the catalogue through the codec, frame by frame."""

from __future__ import annotations

import copy
import math
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable

import pytest
import yaml

from firmware_protocol import codec
from rig.config import DEFAULT_CONFIG, RigConfig
from rig.loading import config_from_dict
from sim_backend.simrig import SimRig

M = codec.messages


class ScriptedHost:
    """Sends host frames to a SimRig and decodes what the nodes answer."""

    def __init__(self, rig: SimRig) -> None:
        self.rig = rig
        self.k = -1  # counter of the last SYNC sent

    def send(self, message) -> list:
        return [codec.decode(fid, data) for fid, data in self.rig.handle(*codec.encode(message))]

    def boot(self) -> list:
        return [codec.decode(fid, data) for fid, data in self.rig.boot(0.0)]

    def sync(self) -> list:
        self.k += 1
        return self.send(M.SYNC(counter=self.k % 16))

    def torque(self, taus, counter: int | None = None) -> list:
        counter = self.k % 16 if counter is None else counter
        slots = list(taus) + [0.0] * (3 - len(taus))
        return self.send(M.TORQUE_CMD(*slots, counter=counter))

    def nmt(self, command, target: int = 0) -> list:
        return self.send(M.NMT(command=command, target_node=target))

    def activate(self) -> None:
        self.boot()
        self.nmt(codec.NmtCommand.ENABLE)
        self.nmt(codec.NmtCommand.BRAKE_OFF)

    def cycle(self, taus) -> list:
        """SYNC, then the torque command answering it (the host's half of one cycle)."""
        out = self.sync()
        self.torque(taus)
        return out


def _default_dict() -> dict:
    return yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))


@pytest.fixture
def make_cfg():
    """make_cfg({"plant.sensor.noise_std": 0.0, ...}) -> the default config with those keys changed."""

    def make(changes: dict | None = None) -> RigConfig:
        data = copy.deepcopy(_default_dict())
        for path, value in (changes or {}).items():
            node = data
            *parents, leaf = path.split(".")
            for key in parents:
                node = node.setdefault(key, {})
            node[leaf] = value
        return config_from_dict(data, "test config")

    return make


@pytest.fixture
def cfg(make_cfg) -> RigConfig:
    return make_cfg()


@pytest.fixture
def host(cfg):
    """host(seed=0, cfg=None) -> a ScriptedHost on a fresh SimRig."""

    def make(seed: int = 0, config: RigConfig | None = None) -> ScriptedHost:
        return ScriptedHost(SimRig(config if config is not None else cfg, seed=seed))

    return make


# --- a host over any medium: the same lockstep script, for the attachment tests --------------------
CYCLE_IDS = (0x180, 0x280, 0x380)  # ENC_STATE, DAQ_A, DAQ_B bases: the frames one SYNC answers


def is_cycle_frame(frame_id: int) -> bool:
    return (frame_id & ~0x7F) in CYCLE_IDS


def lockstep_script(
    send: Callable[[int, bytes], None],
    recv: Callable[[float], tuple[int, bytes] | None],
    *,
    cycles: int = 40,
    nodes: int = 4,
    timeout: float = 5.0,
) -> list[tuple[int, bytes]]:
    """Wait for every node's heartbeat, activate, run `cycles` SYNC cycles; return the cycle frames seen.

    Every wait is bounded by `timeout`; a missing answer fails the test naming the cycle.
    """
    seen: set[int] = set()
    deadline = time.monotonic() + timeout
    while len(seen) < nodes:
        left = deadline - time.monotonic()
        assert left > 0, f"heartbeats seen from nodes {sorted(seen)} only, within {timeout} s"
        frame = recv(min(left, 0.1))
        if frame is not None and frame[0] & ~0x7F == 0x700:
            seen.add(frame[0] & 0x7F)
    for command in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
        send(*codec.encode(M.NMT(command=command, target_node=0)))
    got: list[tuple[int, bytes]] = []
    for k in range(cycles):
        send(*codec.encode(M.SYNC(counter=k % 16)))
        answers = 0
        deadline = time.monotonic() + timeout
        while answers < 5:
            left = deadline - time.monotonic()
            assert left > 0, f"cycle {k}: {answers} of 5 answers within {timeout} s"
            frame = recv(min(left, 0.1))
            if frame is not None and is_cycle_frame(frame[0]):
                assert codec.decode(*frame).counter == k % 16, f"cycle {k}: stale answer {frame}"
                got.append(frame)
                answers += 1
        tau = 0.3 * math.sin(0.1 * k)
        send(*codec.encode(M.TORQUE_CMD(tau, 0.2, -tau, counter=k % 16)))
    return got


def reference_frames(cfg: RigConfig, seed: int, cycles: int = 40) -> list[tuple[int, bytes]]:
    """What lockstep_script must see, from a SimRig fed the same frames in this process."""
    rig = SimRig(cfg, seed=seed)
    out = rig.boot(0.0)

    def send(fid: int, data: bytes) -> None:
        out.extend(rig.handle(fid, data))

    def recv(timeout: float):
        return out.pop(0) if out else None

    return lockstep_script(send, recv, cycles=cycles)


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
def lockstep():
    """The lockstep_script function: lockstep(send, recv) -> the cycle frames seen."""
    return lockstep_script


@pytest.fixture
def reference():
    """The reference_frames function: reference(cfg, seed) -> what lockstep must see."""
    return reference_frames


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

"""A scripted host for the simulated nodes: it speaks the catalogue through the codec, frame by frame."""

from __future__ import annotations

import copy
import math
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


@pytest.fixture
def lockstep():
    """The lockstep_script function: lockstep(send, recv) -> the cycle frames seen."""
    return lockstep_script


@pytest.fixture
def reference():
    """The reference_frames function: reference(cfg, seed) -> what lockstep must see."""
    return reference_frames

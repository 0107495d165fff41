"""A scripted host for the simulated nodes: it speaks the catalogue through the codec, frame by frame."""

from __future__ import annotations

import copy

import pytest
import yaml

from firmware_protocol import codec
from rig.config import DEFAULT_CONFIG, RigConfig, config_from_dict
from sim_backend.rig import SimRig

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

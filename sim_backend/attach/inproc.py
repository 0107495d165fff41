"""The simulated rig on the in-process `uarm-sim` python-can interface: `rig run`'s default backend.

The attachment puts a SimRig on a channel of its own (a fresh name per run unless one is given, so
runs in several threads of one process, as on a Dask worker, never share a bus); the host then opens
`can.Bus(interface="uarm-sim", channel=...)` like any other python-can bus. No thread: every frame is
handled in the host's send (sim_backend.can_interface).
"""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Iterator
from typing import TYPE_CHECKING

from rig.config import RigConfig
from sim_backend.can_interface import INTERFACE, Channel, SimBusError, register, unregister
from sim_backend.errors import SimError

from .base import Attachment

if TYPE_CHECKING:
    from sim_backend.simrig import SimRig

_serial = itertools.count()


class InProcAttachment(Attachment):
    kind = INTERFACE

    def __init__(self, cfg: RigConfig, *, seed: int = 0, channel: str | None = None,
                 rig: SimRig | None = None) -> None:
        super().__init__(cfg, seed=seed, rig=rig)
        self.channel = channel if channel is not None else f"uarm-{os.getpid()}-{next(_serial)}"
        self._bus_channel = Channel(self.channel, self.rig, self.lock)

    def start(self) -> None:
        register(self._bus_channel)  # the nodes boot when the host's bus joins
        self._opened = True

    def check(self) -> None:
        failure = self._bus_channel.failure
        if failure is not None:
            raise SimBusError(f"sim {INTERFACE} attachment failed: {type(failure).__name__}: "
                              f"{failure}") from failure

    def stop(self) -> None:
        if self._opened:
            self._opened = False
            unregister(self._bus_channel)
        self.check()

    def connection(self) -> dict[str, object]:
        return {"bus": {"kind": "can", "can": {"interface": INTERFACE, "channel": self.channel}}}

    def host_config(self, cfg: RigConfig) -> RigConfig:
        """cfg with its bus set to this attachment's channel (what the host opens)."""
        can_cfg = cfg.bus.can.model_copy(update={"interface": INTERFACE, "channel": self.channel,
                                                 "fd": False, "options": {}})
        return cfg.model_copy(update={"bus": cfg.bus.model_copy(update={"kind": "can", "can": can_cfg})})


@contextlib.contextmanager
def inproc_sim(cfg: RigConfig, *, seed: int = 0, channel: str | None = None) -> Iterator[InProcAttachment]:
    """The simulated rig on a `uarm-sim` channel for the `with` block; open the host on
    `sim.host_config(cfg)`. `.rig` is the SimRig (`.rig.plant.state` the true plant), `.lock` guards it.
    A failure of the nodes is raised in the host's send that met it, and again on exit."""
    sim = InProcAttachment(cfg, seed=seed, channel=channel)
    sim.start()
    try:
        yield sim
    finally:
        sim.stop()


__all__ = ["InProcAttachment", "SimError", "inproc_sim"]

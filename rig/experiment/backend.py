"""Where a run gets its rig: the transport, the clock, and (simulation only) the plant's truth.

This is the composition point: the only place the runner meets sim_backend, imported when `sim` is
asked for. `sim` puts a simulated rig on an in-process `uarm-sim` python-can channel of its own and runs
in lockstep; `rig` opens the configured bus and paces by the wall clock. Everything after this is the
same code for both.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

from rig.clock import Clock, LockstepClock, PacedLockstepClock, WallClock
from rig.config import RigConfig
from rig.transport import Transport, open_transport

from .cycle import Truth

BackendKind = Literal["sim", "rig"]


@dataclass
class Backend:
    kind: BackendKind
    cfg: RigConfig  # the config the host runs on (for sim: its bus is the simulated rig's channel)
    transport: Transport
    clock: Clock
    truth: Truth | None = None  # the true plant state now, as floats (sim only)
    sim: Any = None  # the attachment (sim only): .rig, .lock, check()
    about: dict[str, str] = field(default_factory=dict)  # what runs, for meta.yaml


@contextlib.contextmanager
def open_backend(cfg: RigConfig, kind: BackendKind, *, seed: int = 0,
                 pace: bool = False) -> Iterator[Backend]:
    """The backend for the `with` block; closed (the simulated rig stopped, its failure raised) on exit.
    `pace` (sim only): lockstep held back to the wall clock, the same run at the real rig's speed."""
    with contextlib.ExitStack() as stack:
        if kind == "sim":
            from sim_backend.attach.inproc import inproc_sim  # the composition point

            sim = stack.enter_context(inproc_sim(cfg, seed=seed))
            host_cfg = sim.host_config(cfg)
            # The host joins the bus after the rig is on its channel: the nodes boot as it joins, so
            # configure needs no wall-clock heartbeat and every frame comes in code order.
            transport = stack.enter_context(open_transport(host_cfg))
            rig = sim.rig
            from sim_backend.plant import state_layout

            def values() -> Any:  # the plant's state_values: floats, no PlantState of arrays to take apart
                return rig.plant.state_values

            truth = Truth(values, state_layout(rig.plant.n))
            # the uarm-sim bus answers inside send(): in lockstep a frame not queued by then is missing
            clock = (PacedLockstepClock if pace else LockstepClock)(cfg.timing, inline=True)
            yield Backend(kind, host_cfg, transport, clock, truth, sim,
                          {"bus": f"uarm-sim:{sim.channel}", "sim_core": rig.core,
                           "clock": "lockstep, paced" if pace else "lockstep"})
        else:
            transport = stack.enter_context(open_transport(cfg))
            yield Backend(kind, cfg, transport, WallClock(cfg.timing), None, None,
                          {"bus": transport.name, "clock": "wall"})

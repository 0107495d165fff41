"""Shared by the fault tests: a config that does not wait long for lost frames, and the safe-state check
on the frames the drives actually received."""

from __future__ import annotations

import time

import pytest

from firmware_protocol.codec import NmtCommand, decode
from rig.loading import load_config

SAFE_WAIT_S = 5.0  # bound on waiting for another thread's bus to deliver the last frames


@pytest.fixture(scope="session")
def cfg():
    """The default config with a 50 ms lockstep bound (the embedded rig answers inside send(), so its host
    waits for nothing; a simulated rig elsewhere costs this wait per frame lost)."""
    base = load_config()
    return base.model_copy(update={"timing": base.timing.model_copy(update={"lockstep_timeout_s": 0.05})})


def _tail(received) -> list:
    """The last three frames the nodes heard, decoded (the HAL's safe state is exactly three frames)."""
    return [decode(fid, data) for _, fid, data in list(received)[-3:]]


def is_safe_state(tail: list) -> bool:
    """Zero torque on every slot, then brake_on and disable to every node (target 0), in that order."""
    if len(tail) != 3:
        return False
    torque, brake, disable = tail
    names = [type(m).__name__ for m in tail]
    return (names == ["TORQUE_CMD", "NMT", "NMT"]
            and all(v == 0.0 for k, v in torque._asdict().items() if k.startswith("torque_"))
            and (brake.command, brake.target_node) == (NmtCommand.BRAKE_ON, 0)
            and (disable.command, disable.target_node) == (NmtCommand.DISABLE, 0))


@pytest.fixture
def safe_state():
    """safe_state(sim) -> (reached, tail): waits (bounded) for the nodes' record to end in the safe state."""

    def wait(sim) -> tuple[bool, list]:
        end = time.monotonic() + SAFE_WAIT_S
        while True:
            with sim.lock:
                tail = _tail(sim.rig.faults.received)
            if is_safe_state(tail) or time.monotonic() > end:
                return is_safe_state(tail), tail
            time.sleep(0.01)

    return wait


@pytest.fixture
def captured_sim(monkeypatch):
    """The simulated rig(s) run_experiment attaches, kept for the test to inspect after the run."""
    import contextlib

    import sim_backend.attach.inproc as inproc

    seen = []
    original = inproc.inproc_sim

    @contextlib.contextmanager
    def capture(cfg, **kwargs):
        with original(cfg, **kwargs) as sim:
            seen.append(sim)
            yield sim

    monkeypatch.setattr(inproc, "inproc_sim", capture)
    return seen


@pytest.fixture
def run_cfg(cfg, request):
    """cfg on a virtual channel of this test's own (python-can virtual channels are process-wide)."""
    channel = "safety-" + request.node.name.replace("[", "-").replace("]", "")
    return cfg.model_copy(update={"bus": cfg.bus.model_copy(update={
        "can": cfg.bus.can.model_copy(update={"channel": channel})})})

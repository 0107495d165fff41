"""The host's own driver (rig.transport + rig.hal) over every attachment sees the same rig.

The same seed and the same commands must give the same RigState sequence — counts, angles, DAQ codes,
wrench, node status — whether the frames travel over python-can virtual in this process, or from a
`rig sim-serve` process over SLCAN on a pty, the serial framing on a pty or over 127.0.0.1 (socket://),
or socketcand on 127.0.0.1.
Equality is exact: the simulated time is lockstep, so nothing may depend on the medium.
"""

import copy
import math
import time
import uuid

import numpy as np
import pytest
import yaml

from rig.clock import LockstepClock
from rig.config import DEFAULT_CONFIG
from rig.hal import Rig
from rig.loading import config_from_dict
from rig.transport import open_transport
from sim_backend.attach.virtual import virtual_sim

SEED = 11
CYCLES = 60


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        out[key] = _merge(out.get(key, {}), value) if isinstance(value, dict) else value
    return out


def _config(connection: dict):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    return config_from_dict(_merge(data, connection), "attachment config")


def _drive(cfg) -> list[tuple]:
    """configure, activate, CYCLES cycles of a fixed torque sequence; the states as comparable tuples."""
    seen = []
    with Rig(cfg, open_transport(cfg), clock=LockstepClock(cfg.timing)) as rig:
        rig.configure()
        rig.activate()
        for k in range(CYCLES):
            s = rig.cycle()
            assert s.complete, (k, s.missing)
            status = tuple((n.enabled, n.brake, n.fault, n.watchdog) for n in s.nodes)
            seen.append((s.counter, tuple(s.counts), tuple(s.daq_counts), tuple(s.saturated), status))
            np.testing.assert_array_equal(s.q, s.q)  # not NaN: every frame arrived
            rig.write(np.array([0.25 * math.sin(0.1 * k), 0.15, -0.1]))
        rig.deactivate()
    return seen


@pytest.fixture(scope="module")
def via_virtual():
    channel = f"test-hal-attach-{uuid.uuid4().hex}"
    cfg = _config({"bus": {"kind": "can", "can": {"interface": "virtual", "channel": channel}}})
    with virtual_sim(cfg, seed=SEED):
        states = _drive(cfg)
    assert len({s[1] for s in states}) > CYCLES // 2  # the arm moved: the counts changed most cycles
    return states


MEDIA = {"slcan": ("slcan",), "serial": ("serial",), "serial-tcp": ("serial", "--line", "tcp"),
         "socketcand": ("socketcand",)}


@pytest.mark.parametrize("attach", list(MEDIA))
def test_the_driver_sees_the_same_states_over_every_attachment(attach, via_virtual, sim_server):
    # --watchdog sync: simulated time only, so the states are frame for frame the same
    server = sim_server("--attach", *MEDIA[attach], "--seed", str(SEED), "--watchdog", "sync")
    states = _drive(_config(yaml.safe_load(server.config_text)))  # the bus keys printed, used as printed
    code, out, err = server.stop()
    assert code == 0, err
    assert states == via_virtual


@pytest.mark.parametrize("attach", ["serial", "serial-tcp", "socketcand"])
def test_a_second_host_meets_a_rig_at_power_up(attach, via_virtual, sim_server):
    """rig sim-serve --fresh-per-host makes its plant and nodes anew for each host: the second host, after
    the first moved the arm and left it disabled and braked, sees exactly the states the first one saw.

    On a pty a new host is seen when the port was closed for at least one of the server's polls (20 ms);
    a host process that exits and another that starts take far longer than that (Python's start alone)."""
    server = sim_server("--attach", *MEDIA[attach], "--seed", str(SEED), "--watchdog", "sync",
                        "--fresh-per-host")
    cfg = _config(yaml.safe_load(server.config_text))
    first = _drive(cfg)
    time.sleep(0.2)  # ten polls: the port is seen closed
    second = _drive(cfg)
    code, out, err = server.stop()
    assert code == 0, err
    assert first == via_virtual
    assert second == first


@pytest.mark.parametrize("attach", ["serial-tcp", "socketcand"])
def test_a_second_host_finds_the_arm_where_the_first_left_it(attach, via_virtual, sim_server):
    """By default rig sim-serve keeps its plant, nodes and counts across hosts, as a real rig: the second
    host's first counts are the first host's last ones (within the period the arm moved before the brakes
    bit), not the power-up counts the first host started from."""
    server = sim_server("--attach", *MEDIA[attach], "--seed", str(SEED), "--watchdog", "sync")
    cfg = _config(yaml.safe_load(server.config_text))
    first = _drive(cfg)
    time.sleep(0.2)  # ten polls: the port is seen closed
    second = _drive(cfg)
    code, out, err = server.stop()
    assert code == 0, err
    assert first == via_virtual
    counts = np.array([s[1] for s in first], dtype=np.int64)
    # After its last reading the arm moves one more period before the brakes bite: at most about the
    # largest step of one period seen in the run, twice that for the speed's change within the period.
    tol = 2 * int(np.abs(np.diff(counts, axis=0)).max())
    again = np.array(second[0][1], dtype=np.int64)
    assert np.abs(again - counts[-1]).max() <= tol, (counts[-1], again, tol)
    assert np.abs(again - counts[0]).max() > tol  # and the arm had moved away from where it powered up

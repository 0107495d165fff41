"""The full cycle against the simulated rig (sim_backend's virtual attachment, and its serial pty for
the serial transport): the HAL's q and wrench agree with the true plant within what the encoder and
the ADC can resolve."""

import contextlib
import uuid

import numpy as np
import pytest

from rig.clock import LockstepClock
from rig.config.bus import SerialBusConfig
from rig.hal import Rig
from rig.loading import load_config
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix
from rig.transport import open_transport

virtual = pytest.importorskip("sim_backend.attach.virtual")


def quiet_cfg():
    """The default rig with an ideal DAQ (no cell noise, no offsets): only quantisation is left."""
    cfg = load_config()
    plant = cfg.plant.model_copy(
        update={"sensor": cfg.plant.sensor.model_copy(update={"noise_std": 0.0, "offset_std": 0.0})}
    )
    can_cfg = cfg.bus.can.model_copy(update={"channel": f"sim-{uuid.uuid4().hex}"})
    return cfg.model_copy(update={"plant": plant, "bus": cfg.bus.model_copy(update={"can": can_cfg})})


@contextlib.contextmanager
def attached(kind, cfg):
    """The simulated rig on `kind`, and the config that points the host's transport at it."""
    if kind == "virtual":
        with virtual.virtual_sim(cfg, seed=1) as sim:
            yield sim, cfg
        return
    serial_attach = pytest.importorskip("sim_backend.attach.serial")
    with serial_attach.SerialAttachment(cfg, seed=1) as sim:
        bus = cfg.bus.model_copy(update={"kind": "serial", "serial": SerialBusConfig(url=sim.path)})
        yield sim, cfg.model_copy(update={"bus": bus})


@pytest.mark.parametrize("kind", ["virtual", "serial"])
def test_full_cycle_matches_the_true_plant(kind):
    cfg = quiet_cfg()
    rad_per_count = np.array([2 * np.pi / j.encoder.counts_per_joint_rev for j in cfg.joints])
    lsb = ChannelScale.from_config(cfg.sensor).newton_per_count
    # Each channel is rounded to the nearest ADC code once (the INA forms the difference before the ADC),
    # so axis i of the wrench is off by at most sum_j |N_ij| * lsb / 2.
    wrench_tol = np.abs(nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)).sum(axis=1) * lsb / 2 + 1e-12
    torques = np.array([0.08, -0.05, 0.02])
    moved = pushed = 0.0
    with attached(kind, cfg) as (sim, cfg):
        with Rig(cfg, open_transport(cfg), clock=LockstepClock(cfg.timing)) as rig:
            rig.configure()
            rig.activate()
            q0 = None
            for k in range(200):
                s = rig.cycle()
                with sim.lock:
                    truth = sim.plant.state
                    q_true, wrench_true, t_true = truth.q.copy(), truth.wrench.copy(), truth.t
                assert s.complete, (k, s.missing)
                assert t_true == pytest.approx(s.t + cfg.timing.period)  # the nodes stepped once for SYNC k
                # The encoder counts whole edges (floor): the reported angle is up to one count below truth.
                err = (q_true - s.q) / rad_per_count
                assert np.all((err > -1e-6) & (err < 1 + 1e-6)), (k, err)
                assert s.wrench_valid
                assert np.all(np.abs(s.wrench - wrench_true) <= wrench_tol), (k, s.wrench - wrench_true)
                q0 = s.q if q0 is None else q0
                moved = max(moved, float(np.abs(s.q - q0).max()))
                pushed = max(pushed, float(np.abs(s.lam).max()))
                rig.write(torques)
    assert moved > 100 * rad_per_count.max()  # the test saw a moving arm, not a parked one
    assert pushed > 100 * lsb  # ... pressing on the rule: the wrench check was not of zeros

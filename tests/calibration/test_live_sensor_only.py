"""A calibration on the simulated rig never arms the drives: they stay disabled and braked throughout,
since nothing supervises the arm while the tool waits on the operator."""

import collections
import contextlib
import uuid

import pytest
import yaml

from firmware_protocol.codec import NmtCommand, decode
from rig.cli import main
from rig.loading import load_config

inproc = pytest.importorskip("sim_backend.attach.inproc")


def test_the_drives_never_get_enable_brake_off_or_torque_during_a_calibration(tmp_path, monkeypatch):
    data = load_config().model_dump(mode="json")
    data["bus"]["can"]["channel"] = f"cal-{uuid.uuid4().hex}"  # a virtual bus of its own
    (tmp_path / "rig.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    seen = []
    original = inproc.inproc_sim

    @contextlib.contextmanager
    def capture(cfg, **kwargs):
        with original(cfg, **kwargs) as sim:
            sim.rig.faults.received = collections.deque()  # every frame, not only the last RECORDED
            seen.append(sim)
            yield sim

    monkeypatch.setattr(inproc, "inproc_sim", capture)
    rc = main(["calibrate", "--backend", "sim", "--config", str(tmp_path / "rig.yaml"),
               "--plan", "configs/loadplans/uarm-basic.yaml", "--out", str(tmp_path / "sensor.yaml"),
               "--no-plot", "--seed", "5", "--samples", "20", "--tare-samples", "40"])
    assert rc == 0 and len(seen) == 1
    frames = [decode(fid, data) for _, fid, data in seen[0].rig.faults.received]
    drives = {j.node_id for j in load_config().joints}
    nmt = [(m.command, m.target_node) for m in frames if type(m).__name__ == "NMT"]
    arming = [(c, n) for c, n in nmt if c in (NmtCommand.ENABLE, NmtCommand.BRAKE_OFF) and n in drives | {0}]
    assert arming == [], arming
    assert not [m for m in frames if type(m).__name__ == "TORQUE_CMD" and any(
        v != 0.0 for k, v in m._asdict().items() if k.startswith("torque_"))]
    for n in drives:  # told explicitly, not left to their power-up state
        assert (NmtCommand.DISABLE, n) in nmt and (NmtCommand.BRAKE_ON, n) in nmt
    daq = load_config().sensor.node_id
    assert (NmtCommand.ENABLE, daq) in nmt  # the record is real: the DAQ was enabled through it
    assert sum(type(m).__name__ == "SYNC" for m in frames) > 37 * 20  # every step was measured

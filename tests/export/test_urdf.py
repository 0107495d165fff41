"""The URDF of the configured arm, loaded by an independent library (pinocchio's parser and dynamics)."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rig.export.urdf import URDF_NAME, urdf_xml
from rig.loading import config_from_dict, load_config
from rig.model.dynamics import PlanarArm

pin = pytest.importorskip("pinocchio", reason="pin (pinocchio), the independent URDF reader, is a test "
                                              "extra: pip install -e '.[test]'")


def _mass_matrix(model, q: np.ndarray) -> np.ndarray:
    data = model.createData()
    m = pin.crba(model, data, q)
    return np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle


@pytest.mark.parametrize("variant", ["paper", "other"])
def test_pinocchio_reads_the_same_mass_matrix_at_random_poses(variant):
    cfg = load_config()
    if variant == "other":  # not Table 2's numbers by accident: other masses, lengths, a 4th inertia
        data = cfg.model_dump(mode="json")
        for link, length in zip(data["arm"]["links"], (0.21, 0.19, 0.25), strict=True):
            k = length * 10
            link.update(mass=0.5 * k, inertia=0.004 * k, length=length, com=0.35 * length)
        cfg = config_from_dict(data)
    model = pin.buildModelFromXML(urdf_xml(cfg))
    assert model.nq == 3 and [model.names[i] for i in range(1, model.njoints)] == [j.name for j in cfg.joints]
    arm = PlanarArm.from_config(cfg)
    rng = np.random.default_rng(25)
    scale = np.max(np.abs(arm.mass_matrix(np.zeros(3))))
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 3)
        # Both are float64 sums of ~20 products of the same numbers (the URDF holds them exactly: repr);
        # rounding is ~1e-16 relative, so 1e-12 of M's largest entry leaves room and still fails on any
        # wrong length, mass, centre of mass or inertia (those change M by > 1e-4 relative).
        np.testing.assert_allclose(_mass_matrix(model, q), arm.mass_matrix(q), rtol=0, atol=1e-12 * scale)


def test_limits_sensor_frame_and_rule_are_in_the_file():
    cfg = load_config()
    model = pin.buildModelFromXML(urdf_xml(cfg))
    j = cfg.joints[1]
    np.testing.assert_allclose([model.lowerPositionLimit[1], model.upperPositionLimit[1]], j.position_limits)
    assert model.velocityLimit[1] == j.velocity_limit and model.effortLimit[1] == j.motor.torque_limit
    data = model.createData()
    q = np.array([0.3, -0.4, 1.1])
    pin.framesForwardKinematics(model, data, q)
    tip = data.oMf[model.getFrameId("sensor")]
    lengths = [lk.length for lk in cfg.arm.links]
    th = np.cumsum(q)
    want = [sum(lengths[i] * np.cos(th[i]) for i in range(3)),
            sum(lengths[i] * np.sin(th[i]) for i in range(3))]
    np.testing.assert_allclose(tip.translation[:2], want, atol=1e-12)  # float rounding of 3 products
    np.testing.assert_allclose(np.arctan2(tip.rotation[1, 0], tip.rotation[0, 0]), th[2], atol=1e-12)
    # the rule lies on the constraint's line y = beta x + b, along it
    from rig.model.constraint import resolve_line

    beta, b = resolve_line(cfg)
    rule = data.oMf[model.getFrameId("rule")]
    x, y = rule.translation[:2]
    assert abs(y - (beta * x + b)) < 1e-12
    np.testing.assert_allclose(rule.rotation[1, 0] / rule.rotation[0, 0], beta, rtol=1e-12)


def test_rig_urdf_writes_the_file_and_every_run_folder_holds_it(tmp_path):
    out = tmp_path / "arm.urdf"
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run([sys.executable, "-c", code, "urdf", "-o", str(out)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert ET.parse(out).getroot().tag == "robot" and out.read_text() == urdf_xml(load_config())
    from rig.experiment.runner import run_experiment

    result = run_experiment(load_config(), out=tmp_path / "run", exact_out=True, duration=0.01)
    assert (result.folder / URDF_NAME).read_text() == out.read_text()

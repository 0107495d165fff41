"""rig excite and rig identify end to end on the simulated rig: a real run folder in, identified.yaml out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from rig.cli import main
from rig.identify.output import plant_of, read, with_model
from rig.identify.recording import IdentifyError
from rig.identify.regressor import BaseSet
from rig.loading import load_config
from rig.model.dynamics import PlanarArm


def _folder(out: str) -> Path:
    for line in out.splitlines():
        if line.startswith("run folder: "):
            return Path(line.removeprefix("run folder: "))
    raise AssertionError(f"no run folder in {out!r}")


@pytest.fixture(scope="module")
def excited(tmp_path_factory):
    """Two 5 s periods of a 3-harmonic design on the default simulated rig (its torque constants 5, -3, 4 %
    off, its masses and inertias 10-20 % off Table 2)."""
    out = tmp_path_factory.mktemp("runs")
    import contextlib
    import io

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert main(["excite", "--out", str(out), "--period", "5", "--harmonics", "3", "--periods", "3",
                     "--seed", "3"]) == 0
    return _folder(text.getvalue())


def test_an_excitation_run_identifies_the_simulated_plant(excited, capsys, tmp_path):
    assert (excited / "excitation.yaml").is_file() and (excited / "samples.bin").is_file()
    assert main(["identify", str(excited), "--out", str(tmp_path), "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "identified: " in out
    identified = read(tmp_path)
    cfg = load_config()
    true = PlanarArm.from_config(cfg, true_plant=True)
    model = PlanarArm.from_config(with_model(cfg, identified))  # the fragment loads as a config
    gain = 1.0 + cfg.plant.torque_constant_error[0]  # π is in joint 1's command units: M / g1
    rng = np.random.default_rng(0)
    worst = 0.0
    for q in rng.uniform(-2.0, 2.0, size=(50, 3)):
        big = true.mass_matrix(q) / gain
        worst = max(worst, float(np.max(np.abs(model.mass_matrix(q) - big) / np.abs(big))))
    # 3 % is the goal for M(q); measured under 0.3 % here (the limit leaves room for the seed)
    assert worst < 0.03, worst
    ratios = np.array(identified["plant"]["torque_constant_error"]) + 1.0
    want = (1.0 + np.array(cfg.plant.torque_constant_error)) / gain
    assert np.allclose(ratios, want, atol=0.01), ratios - want  # ~0.1 % measured
    base = BaseSet.of(PlanarArm.from_config(cfg), cfg.plant.coulomb_velocity)
    assert base.n_inertial == 5


def test_a_run_too_short_for_a_period_after_the_approach_is_refused_in_one_line(tmp_path, capsys):
    assert main(["excite", "--out", str(tmp_path), "--period", "2", "--harmonics", "2", "--periods", "1",
                 "--seed", "1"]) == 0
    folder = _folder(capsys.readouterr().out)
    assert main(["identify", str(folder), "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "too short: no whole period of 2 s after the approach and 1 skipped" in err[0]
    assert not (folder / "identified.yaml").exists()


@pytest.mark.parametrize("controller", ["fs1", "nom"])
def test_the_twin_of_a_run_matches_its_table_4_indices(excited, controller, tmp_path, capsys):
    """The recorded run is the default simulated rig (the hidden plant, to the twin); its twin runs the
    same controller on the plant identified from the excitation. The issue's goal is 5 % per index; the
    default plant measures under 3.5 % for L2 and under 1 % for the energies."""
    assert main(["identify", str(excited), "--out", str(tmp_path), "--no-plot"]) == 0
    assert main(["run", "--controller", controller, "--out", str(tmp_path)]) == 0
    recorded = _folder(capsys.readouterr().out)
    assert main(["twin", str(recorded), "--identified", str(tmp_path), "--out", str(tmp_path),
                 "--no-plot"]) == 0
    out = capsys.readouterr().out
    twin = Path(out.split("twin run folder: ")[1].splitlines()[0])
    doc = yaml.safe_load((twin / "twin.yaml").read_text(encoding="utf-8"))
    assert doc["twin_completed"] is True
    for key, row in doc["indices"].items():
        assert abs(row["relative"]) < 0.05, (key, row)


def test_the_twin_refuses_an_arm_its_plant_cannot_carry(tmp_path):
    cfg = load_config()
    identified = {"arm": {"links": [{"mass": 1.0, "inertia": 0.01, "length": link.length, "com": link.com}
                                    for link in cfg.arm.links]}, "plant": {}, "source": "x.yaml"}
    identified["arm"]["links"][1]["com"] = 0.1
    with pytest.raises(IdentifyError, match=r"x.yaml: arm.links\[2\].com 0.1 m is not the run's 0.096 m"):
        plant_of(cfg, identified)


def test_the_identified_arm_as_noms_nominal_model_lowers_its_tracking_error(excited, tmp_path, capsys):
    """On the default simulated plant (10-20 % off Table 2): NOM's L2 with Table 2 against NOM's L2 with
    the identified arm, the plant the same. Measured 0.0120 -> 0.0108 rad; what is left is the torque
    constants' differences, which NOM's model has no place for."""
    assert main(["identify", str(excited), "--out", str(tmp_path), "--no-plot"]) == 0
    assert main(["run", "--controller", "nom", "--out", str(tmp_path)]) == 0
    recorded = _folder(capsys.readouterr().out)
    assert main(["twin", str(recorded), "--identified", str(tmp_path), "--out", str(tmp_path),
                 "--as-nominal", "--no-plot"]) == 0
    out = capsys.readouterr().out
    twin = Path(out.split("twin run folder: ")[1].splitlines()[0])
    doc = yaml.safe_load((twin / "twin.yaml").read_text(encoding="utf-8"))
    assert doc["identified_as"] == "nominal model"
    l2 = doc["indices"]["L2_rad"]
    assert l2["twin"] < 0.97 * l2["recorded"], l2  # measured 10 % lower (same seed, same noise)


def test_a_run_on_the_rule_is_refused_in_one_line(tmp_path, capsys):
    assert main(["run", "--controller", "nom", "--duration", "2.5", "--out", str(tmp_path)]) == 0
    folder = _folder(capsys.readouterr().out)
    assert main(["identify", str(folder), "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a run on the rule (task.constraint set)" in err[0], err

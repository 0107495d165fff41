"""rig tune on a toy space, on a real LocalCluster: the search matches or beats Table 3 on its objective."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.campaign.tune import load_tune_spec, new_folder, tune
from rig.config import DEFAULT_CONFIG
from rig.loading import load_config

optuna = pytest.importorskip("optuna")
pytest.importorskip("distributed")

TOY = f"""
name: toy
base: {DEFAULT_CONFIG}
controller: fs1
duration: 0.3
trials: 8
sampler: tpe
seed: 1
objective: {{L2_rad: 1.0, E_tau_Nms: 0.01}}
plants:
  vary: {{plant.mass_factors.0: {{uniform: [1.0, 1.3]}}}}
  lhs: {{samples: 2, seed: 3}}
space:
  control.p: {{uniform: [1.0, 6.0]}}
  control.k0: {{loguniform: [0.1, 2.0]}}
"""


def test_toy_tuning_is_at_least_as_good_as_table_3_on_its_objective(tmp_path: Path) -> None:
    spec_path = tmp_path / "toy.yaml"
    spec_path.write_text(TOY)
    spec = load_tune_spec(spec_path)
    assert len(spec.plants) == 2 and [d.path for d in spec.space] == ["control.p", "control.k0"]
    folder = new_folder(tmp_path, spec.name, spec.text)
    out = tune(spec, folder, workers=2, progress=False)

    study = optuna.load_study(study_name="toy", storage=f"sqlite:///{folder / 'campaign.sqlite'}")
    trials = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(trials) == 8
    baseline = [t for t in trials if t.user_attrs.get("baseline")]
    assert len(baseline) == 1 and baseline[0].params == {"control.p": 2.5, "control.k0": 0.35}  # Table 3
    searched = [t for t in trials if not t.user_attrs.get("baseline")]
    assert min(t.value for t in searched) <= baseline[0].value
    # The objective is the mean over the plants of L2 + 0.01 E_tau, recomputed from the per-plant indices.
    for t in trials:
        per = t.user_attrs["per_plant"]
        mean = sum(r["L2_rad"] + 0.01 * r["E_tau_Nms"] for r in per) / len(per)
        assert t.value == pytest.approx(mean, rel=1e-12)

    # The chosen gains come out as a config `rig run --config` loads, with those gains in it.
    assert out.chosen["trial"] == study.best_trial.number
    cfg = load_config(folder / "tuned.yaml")
    assert cfg.control.p == pytest.approx(study.best_trial.params["control.p"])
    assert cfg.control.k0 == pytest.approx(study.best_trial.params["control.k0"])
    assert cfg.control.controller == "fs1"
    assert (folder / "pareto.png").read_bytes()[:4] == b"\x89PNG"


def test_tuning_spec_mistakes_are_named(tmp_path: Path) -> None:
    from rig.campaign.spec import SpecError

    def error(text: str) -> str:
        p = tmp_path / "t.yaml"
        p.write_text(text)
        with pytest.raises(SpecError) as info:
            load_tune_spec(p)
        return str(info.value)

    assert "space.control.q: control.q: unknown key path" in error(TOY.replace("control.p:", "control.q:"))
    assert "sampler: tpe is for a scalar objective" in error(TOY.replace(
        "objective: {L2_rad: 1.0, E_tau_Nms: 0.01}", "objective: [L2_rad, E_tau_Nms]"))
    assert "plants.vary.plant.mass_factors.0.uniform: bad range" in error(
        TOY.replace("[1.0, 1.3]", "[1.3, 1.0]"))
    assert "space: the lo corner on plant 0 is refused by the config: control.k0" in error(
        TOY.replace("{loguniform: [0.1, 2.0]}", "{uniform: [-1.0, 2.0]}"))

"""Specs: what they expand to, and every bad one refused with one line naming its key path, before any run."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from rig.campaign.spec import SpecError, load_spec, plan_from_text
from rig.config import DEFAULT_CONFIG

from .conftest import BIN

HEAD = f"base: {DEFAULT_CONFIG}\ncontrollers: [nom, fs1]\nduration: 0.3\n"


def plan(text: str, tmp_path: Path):
    return plan_from_text(HEAD + text, "spec.yaml", tmp_path)


def refused(text: str, tmp_path: Path) -> str:
    with pytest.raises(SpecError) as info:
        plan(text, tmp_path)
    return str(info.value)


def test_lists_and_grids_make_a_product_and_every_controller_runs_every_scenario(tmp_path: Path) -> None:
    p = plan("vary:\n  seed: {range: [0, 3]}\n  control.p: {grid: [1.0, 3.0, 5]}\n"
             "  plant.mass_factors: [[1.0, 1.0, 1.0], [1.2, 1.2, 1.3]]\n", tmp_path)
    assert len(p.runs) == 3 * 5 * 2 * 2
    assert p.parameters == ["seed", "control.p", "plant.mass_factors"]
    assert [r.values["control.p"] for r in p.runs[:20:4]] == [1.0, 1.5, 2.0, 2.5, 3.0]
    assert {type(r.values["seed"]) for r in p.runs} == {int}  # the config's seed is an int: it stays one
    per_scenario = {}
    for r in p.runs:
        per_scenario.setdefault(r.scenario, []).append((r.controller, tuple(map(str, r.values.values()))))
    assert all(sorted(c for c, _ in v) == ["fs1", "nom"] and len({vals for _, vals in v}) == 1
               for v in per_scenario.values())


def test_latin_hypercube_is_seeded_and_stratified(tmp_path: Path) -> None:
    text = "vary:\n  plant.mass_factors[*]: {uniform: [1.0, 1.3]}\n  plant.coulomb_velocity: " \
           "{loguniform: [0.0005, 0.002]}\nlhs: {samples: 20, seed: 4}\n"
    a, b = plan(text, tmp_path), plan(text, tmp_path)
    assert [r.values for r in a.runs] == [r.values for r in b.runs]
    assert a.parameters == ["plant.mass_factors[0]", "plant.mass_factors[1]", "plant.mass_factors[2]",
                            "plant.coulomb_velocity"]
    m0 = np.array([r.values["plant.mass_factors[0]"] for r in a.runs[::2]])
    # Latin hypercube: each of the 20 equal strata of [1.0, 1.3) holds exactly one sample.
    assert sorted(np.floor((m0 - 1.0) / 0.3 * 20).astype(int)) == list(range(20))
    other = plan(text.replace("seed: 4", "seed: 5"), tmp_path)
    assert [r.values for r in other.runs] != [r.values for r in a.runs]


@pytest.mark.parametrize(("vary", "expected"), [
    ("plant.mass_factor: [1.0]", "spec.yaml: vary.plant.mass_factor: plant.mass_factor: unknown key path "
                                 "(plant has no key 'mass_factor'"),
    ("plant.mass_factors[3]: [1.0]", "vary.plant.mass_factors[3]: plant.mass_factors[3]: index [3] out of "
                                     "range (plant.mass_factors has 3 entries)"),
    ("control.p.x: [1.0]", "vary.control.p.x: control.p.x: control.p is not a section"),
    ("control.p: {grid: [3.0, 1.0, 4]}", "vary.control.p: bad range: start must be below stop"),
    ("control.p: {grid: [1.0, 3.0, 0]}", "vary.control.p: bad range: num must be a whole number >= 1"),
    ("control.p: {uniform: [2.0, 1.0]}", "vary.control.p.uniform: bad range: uniform needs lo < hi"),
    ("control.p: {loguniform: [0.0, 1.0]}", "bad range: loguniform needs 0 < lo < hi"),
    ("seed: {range: [5, 5]}", "vary.seed: bad range: range(5, 5) is empty"),
    ("seed: [0.5]", "vary.seed[0]: expected an integer"),
    ("seed: {uniform: [0, 9]}", "seed is an integer in the config: use integers"),
    ("control.p: {beta: [1, 2]}", "vary.control.p: unknown kind 'beta'"),
    ("control.controller: [nn1]", "list the controllers under controllers: instead"),
])
def test_a_bad_vary_entry_is_one_line_naming_its_key_path(vary: str, expected: str, tmp_path: Path) -> None:
    message = refused(f"vary:\n  {vary}\n", tmp_path)
    assert expected in message
    assert "\n" not in message


def test_a_value_the_config_refuses_names_the_scenario_and_the_config_key(tmp_path: Path) -> None:
    message = refused("vary:\n  control.p: [1.0, -2.0]\n", tmp_path)
    assert message.startswith("spec.yaml: vary: scenario 1 (control.p = -2.0) under nom is refused by the "
                              "config: control.p:")
    assert "\n" not in message
    message = refused("vary:\n  plant.mass_factors: [[1.0, 1.0]]\n", tmp_path)
    assert "plant.mass_factors has 2 entries, expected one per joint (3)" in message


def test_top_level_mistakes_are_named(tmp_path: Path) -> None:
    assert "spec.yaml: controler: unknown key" in refused("controler: [fs1]\n", tmp_path)
    assert "controllers[1]: unknown controller 'fs3'" in plan_error(
        f"base: {DEFAULT_CONFIG}\ncontrollers: [fs1, fs3]\n", tmp_path)
    assert "lhs: distributions need lhs" in refused("vary:\n  control.p: {uniform: [1.0, 2.0]}\n", tmp_path)
    assert "duration: must be > 0 s" in plan_error(f"base: {DEFAULT_CONFIG}\nduration: -1\n", tmp_path)
    assert "not valid YAML at line" in plan_error("vary: {a[0]: 1}\n", tmp_path)
    missing = tmp_path / "nope.yaml"
    assert f"base: cannot read config {missing}" in plan_error(f"base: {missing}\n", tmp_path)


def plan_error(text: str, tmp_path: Path) -> str:
    with pytest.raises(SpecError) as info:
        plan_from_text(text, "spec.yaml", tmp_path)
    return str(info.value)


def test_base_path_is_relative_to_the_spec(tmp_path: Path) -> None:
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "rig.yaml").write_text(DEFAULT_CONFIG.read_text())
    spec = tmp_path / "configs" / "s.yaml"
    spec.write_text("base: rig.yaml\ncontrollers: [fs1]\n")
    assert len(load_spec(spec).runs) == 1


def test_cli_refuses_a_bad_spec_before_anything_runs(tmp_path: Path) -> None:
    spec = tmp_path / "bad.yaml"
    spec.write_text(HEAD + "vary:\n  control.k0: [0.35, -0.1]\n")
    out = tmp_path / "campaigns"
    proc = subprocess.run([str(BIN / "rig"), "sweep", str(spec), "--workers", "1", "--out", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"rig sweep: error: {spec}: vary: scenario 1 ")
    assert "control.k0" in lines[0]
    assert not out.exists()  # no campaign folder, no cluster, no run


def test_the_committed_campaign_specs_are_valid() -> None:
    from rig.campaign.tune import load_tune_spec

    folder = DEFAULT_CONFIG.parent / "campaigns"
    sweeps = sorted(folder.glob("table4-*.yaml"))
    assert [p.name for p in sweeps] == ["table4-choices.yaml", "table4-observer.yaml", "table4-plants.yaml",
                                          "table4-seeds.yaml"]
    assert {p.name: len(load_spec(p).runs) for p in sweeps} == {
        "table4-choices.yaml": 30, "table4-observer.yaml": 25, "table4-plants.yaml": 200,
        "table4-seeds.yaml": 100}
    tuning = load_tune_spec(folder / "tune-fs1.yaml")
    assert len(tuning.plants) == 4 and tuning.multi and tuning.sampler == "nsga2"


# --- sizes and reading (issue 23 items 5, 6) ---------------------------------------------------------------
@pytest.mark.parametrize(("vary", "count"), [
    ("seed: {range: [0, 1000000000]}", "1000000000 scenarios x 2 controllers = 2000000000 runs"),
    ("seed: {range: [0, 100000000000000000000000000000]}", "1e+29 scenarios x 2 controllers = 2e+29 runs"),
    ("control.p: {grid: [1.0, 2.0, 1000]}\n  control.rho[0]: {grid: [1.0, 2.0, 1000]}\n"
     "  plant.coulomb_velocity: {grid: [0.001, 0.002, 1000]}", "1000000000 scenarios x 2 controllers"),
    ("seed: {range: [0, 50001]}", "50001 scenarios x 2 controllers = 100002 runs"),  # just beyond
])
def test_a_spec_beyond_the_run_limit_is_refused_from_its_sizes(tmp_path: Path, vary: str, count: str) -> None:
    """Before, the 1000**3 grid was built until MemoryError (48 s, 3.8 GB). Refused from the sizes, nothing
    built: the refusal of 10^32 runs returns as fast as that of 100 002 (no timing asserted)."""
    msg = refused(f"vary:\n  {vary}\n", tmp_path)
    assert f"spec.yaml: vary: {count}" in msg and "beyond the 100000 runs a spec may make" in msg, msg
    assert "\n" not in msg


def test_the_issue_s_seed_range_is_one_line_not_an_overflow(tmp_path: Path) -> None:
    msg = refused("vary:\n  seed: {range: [0, 100000000000000000000000000000000]}\n", tmp_path)  # 10**32
    assert msg == "spec.yaml: vary.seed.range.1: an integer of 33 digits: more than 30 is beyond any value " \
                  "read here (line 5)", msg


def test_the_run_limit_counts_latin_hypercube_samples_and_tune_trials(tmp_path: Path) -> None:
    msg = refused("vary:\n  seed: [0, 1]\n  control.p: {uniform: [1.0, 2.0]}\nlhs: {samples: 30000}\n",
                  tmp_path)
    assert "vary: 60000 scenarios x 2 controllers = 120000 runs" in msg, msg
    from rig.campaign.tune import tune_spec_from_text

    with pytest.raises(SpecError, match=r"plants\.vary: 1000 scenarios x 1000 trials = 1000000 runs"):
        tune_spec_from_text(f"base: {DEFAULT_CONFIG}\ntrials: 1000\nplants:\n  vary:\n    seed: "
                            "{range: [0, 1000]}\nspace:\n  control.p: {uniform: [1.0, 2.0]}\n",
                            "tune.yaml", tmp_path)


def test_sweep_check_refuses_a_huge_spec_in_one_line(tmp_path: Path) -> None:
    spec = tmp_path / "huge.yaml"
    spec.write_text(HEAD + "vary:\n  seed: {range: [0, 1000000000]}\n")
    done = subprocess.run([str(BIN / "rig"), "sweep", str(spec), "--check"], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2 and done.stdout == "", (done.stdout, done.stderr)
    assert done.stderr.strip().endswith("beyond the 100000 runs a spec may make (docs/config.md)")
    assert done.stderr.count("\n") == 1, done.stderr


@pytest.mark.parametrize("loader", ["sweep", "tune"])
@pytest.mark.parametrize(("content", "expected"), [
    ("name: M\xfcller\n".encode("latin-1"), "is not UTF-8 text (byte 0xfc at offset 7)"),
    (b"name: a\n1: b\n", "(top level): key 1 (line 2) is read as int, not text: quote it"),  # once TypeError
    (b"vary:\n  seed: [1, 2]\n  seed: [3]\n", "vary.seed: key given twice (lines 2 and 3)"),
    (b"duration: " + b"7" * 5000 + b"\n", "duration: an integer of 5000 digits"),
])
def test_specs_are_read_by_the_shared_reader(tmp_path: Path, loader: str, content: bytes,
                                             expected: str) -> None:
    from rig.campaign.tune import load_tune_spec

    path = tmp_path / "spec.yaml"
    path.write_bytes(content)
    with pytest.raises(SpecError) as info:
        (load_spec if loader == "sweep" else load_tune_spec)(path)
    assert str(info.value).startswith(f"{path}: ") and expected in str(info.value), info.value


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_a_spec_that_is_not_a_regular_file_is_refused_unopened(tmp_path: Path, special: str) -> None:
    import os

    from rig.campaign.tune import load_tune_spec

    path = Path(special)
    if special == "fifo":
        path = tmp_path / "spec.fifo"
        os.mkfifo(path)
    for load, what in ((load_spec, "campaign spec"), (load_tune_spec, "tuning spec")):
        with pytest.raises(SpecError, match=f"{what} is a (character device|FIFO), not a regular file"):
            load(path)

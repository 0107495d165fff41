"""`rig calibrate` on damaged or hostile input: one line naming the file, line or step, never a traceback, and
no calibration written from a recording the wire could not have carried (issue 12, item 7)."""

import pytest
import yaml

from rig.cli import main

PLAN = "configs/loadplans/uarm-basic.yaml"
NOISE = 0.007


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("rig calibrate: error: ") and "Traceback" not in err and len(err.splitlines()) == 1
    return err


def _edit_row(rec, column: int, value: str) -> None:
    """Replace one field of the first data row of step 3."""
    lines = rec.read_text().splitlines()
    i = next(i for i, ln in enumerate(lines) if ln.startswith("3,"))
    fields = lines[i].split(",")
    fields[column] = value
    lines[i] = ",".join(fields)
    rec.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(("column", "value", "fragment"), [
    (1, "9" * 30, "c1 = 999999999999999999999999999999 is outside the ADC's code range [-32768, 32767]"),
    (3, "99999999", "c3 = 99999999 is outside the ADC's code range"),  # out of range, not "not steady"
    (7, str(2**62), f"saturated = {2**62} is not six flag bits (0..63)"),
    (7, "-1", "saturated = -1 is not six flag bits"),
    (0, "-3", "step -3 is not a step number"),
])
def test_a_value_the_wire_cannot_carry_is_refused(synth, plan, sensor, true_map, tmp_path, capsys,
                                                  column, value, fragment):
    rec = synth(plan, sensor, *true_map, NOISE)
    _edit_row(rec, column, value)
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "--plan", PLAN, "--recording", str(rec), "--out", str(out)]) == 2
    err = _error(capsys)
    assert fragment in err and "rec.csv: line " in err, err
    assert not out.exists()


def test_a_binary_recording_or_plan_is_one_line(synth, plan, sensor, true_map, tmp_path, capsys):
    blob = tmp_path / "blob.bin"
    blob.write_bytes(b"\x00\xff\xfe\x89binary" * 100)
    assert main(["calibrate", "--plan", PLAN, "--recording", str(blob)]) == 2
    assert "not a calibration recording (not UTF-8 at byte 1)" in _error(capsys)
    assert main(["calibrate", "--plan", str(blob), "--recording", str(blob)]) == 2
    assert "load plan is not UTF-8 text" in _error(capsys)


def test_a_nan_load_point_is_refused_before_the_fit(tmp_path, capsys):
    """at_mm: [0, .nan, 0] gave a LinAlgError traceback; now the plan is refused naming step and key."""
    doc = yaml.safe_load(open(PLAN, encoding="utf-8"))
    doc["steps"][0] = {"mass": 0.5, "direction": "+X", "at_mm": [0, float("nan"), 0]}
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "c.yaml"
    assert main(["calibrate", "--plan", str(path), "--recording", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "invalid load plan" in err and "step 1.at_mm.1: Input should be a finite number" in err, err
    assert "Traceback" not in err and not (tmp_path / "c.yaml").exists()


def test_a_non_finite_plan_is_named_by_step_and_key(tmp_path, capsys):
    from rig.calibration.errors import PlanError
    from rig.calibration.plan import load_plan

    doc = yaml.safe_load(open(PLAN, encoding="utf-8"))
    for step, fragment in [
        ({"mass": 0.5, "direction": "+X", "at_mm": [0, float("nan"), 0]}, "step 1.at_mm.1: Input should"),
        ({"mass": float("inf"), "direction": "+X"}, "step 1.mass: Input should be a finite number"),
        ({"mass": "0.5", "direction": "+X"}, "step 1.mass: Input should be a valid number"),
        ({"wrench": [0, 0, 0, 0, 0, True]}, "step 1.wrench.5: Input should be a valid number"),
    ]:
        doc["steps"][0] = step
        path = tmp_path / "plan.yaml"
        path.write_text(yaml.safe_dump(doc))
        with pytest.raises(PlanError) as info:
            load_plan(path)
        assert fragment in str(info.value), str(info.value)

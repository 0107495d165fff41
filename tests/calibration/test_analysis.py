"""Recording -> analysis -> calibration YAML -> the DAQ device, on synthetic sensors; and the refusals."""

import numpy as np
import pytest
import yaml

from rig.calibration.analysis import analyse
from rig.calibration.errors import FitError, NotSteady, RecordingError
from rig.calibration.output import calibration_document, write_calibration
from rig.calibration.plan import plan_from_dict
from rig.calibration.record import file_record
from rig.calibration.recording import read_recording
from rig.calibration.report import format_report
from rig.devices.calibration import load_calibration
from rig.devices.daq import ForceSensorDaq
from rig.sensor.channels import ChannelScale

NOISE = 0.007  # N per channel, as the simulated DAQ (sqrt(2) * 0.005 N per cell)


def test_recording_round_trip_keeps_counts_and_flags(plan, sensor, true_map, synth):
    path = synth(plan, sensor, *true_map, NOISE)
    rec = read_recording(path)
    assert rec.plan == "uarm-basic" and sorted(rec.steps) == list(range(43))
    assert rec.steps[0].counts.shape == (1000, 6) and rec.steps[5].counts.shape == (200, 6)
    np.testing.assert_allclose(rec.wrenches[3], plan.steps[2].wrench, rtol=1e-9)


def test_analysis_of_a_synthetic_sensor(plan, sensor, true_map, synth, tmp_path):
    a, f0 = true_map
    result = analyse(plan, sensor, read_recording(synth(plan, sensor, a, f0, NOISE)))
    fit = result.fit
    # within 5 of its own standard uncertainties (see test_fit for why those are right)
    np.testing.assert_array_less(np.abs(fit.matrix - np.linalg.inv(a)), 5 * fit.matrix_std)
    # residuals are the noise seen through C: per axis sqrt(sum_j C_ij^2) * 0.007 N (+ quantisation)
    lsb = ChannelScale.from_config(sensor).newton_per_count
    sigma_w = np.sqrt((np.linalg.inv(a) ** 2).sum(axis=1) * (NOISE**2 + lsb**2 / 12))
    np.testing.assert_allclose(result.fit_figures.rms, sigma_w, rtol=0.05)  # 8200 samples: ~1 % error
    v = result.validation
    assert v.method == "held-out steps" and v.figures.samples == 6 * 200
    np.testing.assert_allclose(v.figures.rms, sigma_w, rtol=0.10)  # 1200 samples, +fit error (~6 % of σ)
    assert (np.abs(v.residuals) <= v.figures.u95).mean() > 0.93
    # the nominal map is ~3 % off this sensor; the report says so per axis
    assert np.abs(result.comparison.gain_error_pct).max() > 0.5
    text = format_report(result)
    assert "validation, held-out steps (1200 samples)" in text and "largest cross-talk" in text


def test_written_calibration_is_what_the_daq_device_applies(plan, sensor, true_map, synth, tmp_path):
    a, f0 = true_map
    result = analyse(plan, sensor, read_recording(synth(plan, sensor, a, f0, NOISE)))
    path = write_calibration(tmp_path / "cal" / "sensor.yaml",
                             calibration_document(result, plan, sensor, "ft-01"))
    doc = yaml.safe_load(path.read_text())
    assert doc["sensor_id"] == "ft-01" and doc["plan"]["name"] == "uarm-basic"
    assert set(doc["quality"]["fit"]["u95_pct_fs"]) == {"Fx", "Fy", "Fz", "Mx", "My", "Mz"}
    cal = load_calibration(path)
    np.testing.assert_allclose(cal.matrix, result.fit.matrix, rtol=1e-11)
    daq = ForceSensorDaq(sensor.model_copy(update={"calibration": str(path)}))
    # a load the fit never saw, through the true sensor without noise: read back to the fit's accuracy
    w = np.array([3.0, -2.0, 4.0, 0.1, -0.15, 0.12])
    counts, _ = ChannelScale.from_config(sensor).to_counts(a @ w + f0)
    err = daq.convert(counts).wrench - w
    np.testing.assert_array_less(np.abs(err), 5 * result.fit_figures.u95 / np.sqrt(200))
    nominal = ForceSensorDaq(sensor).convert(counts).wrench - w
    assert np.linalg.norm(err / result.fs) < 0.1 * np.linalg.norm(nominal / result.fs)
    rec = file_record(path)
    assert rec["sha256"] and len(rec["sha256"]) == 64 and rec["path"].endswith("sensor.yaml")


def test_a_recording_for_another_plan_or_load_is_refused_with_the_step(plan, sensor, true_map, synth):
    path = synth(plan, sensor, *true_map, NOISE)
    text = path.read_text()
    other = path.with_name("other.csv")
    other.write_text(text.replace("# plan: uarm-basic", "# plan: other"))
    with pytest.raises(RecordingError, match=r"recorded for plan 'other', not 'uarm-basic'"):
        analyse(plan, sensor, read_recording(other))
    header_7 = next(line for line in text.splitlines() if line.startswith("# step 7:"))
    other.write_text(text.replace(header_7, "# step 7: 1 2 3 0 0 0"))
    with pytest.raises(RecordingError, match=r"step 7: recorded under the load \[1 2 3 0 0 0\] but the plan"):
        analyse(plan, sensor, read_recording(other))
    other.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("12,")) + "\n")
    with pytest.raises(RecordingError, match=r"step 12: no samples recorded"):
        analyse(plan, sensor, read_recording(other))
    other.write_text(text + "43,0,0,0,0,0,0,0\n")
    with pytest.raises(RecordingError, match=r"step 43 is not in the plan, which has steps 1..42"):
        analyse(plan, sensor, read_recording(other))
    other.write_text(text + "5,1,2,x,4,5,6,0\n")
    with pytest.raises(RecordingError, match=r"line \d+: expected 8 integers"):
        read_recording(other)


def test_samples_near_the_adc_limits_are_rejected_and_counted(plan, sensor, true_map, synth):
    path = synth(plan, sensor, *true_map, NOISE)
    lines = path.read_text().splitlines()
    top = ChannelScale.from_config(sensor).max_count
    # five samples of step 9 hit the rail on channel 4, three of step 2 are flagged by the node
    hit = [i for i, ln in enumerate(lines) if ln.startswith("9,")][:5]
    for i in hit:
        f = lines[i].split(",")
        f[4] = str(top - 10)
        lines[i] = ",".join(f)
    flag = [i for i, ln in enumerate(lines) if ln.startswith("2,")][:3]
    for i in flag:
        lines[i] = lines[i].rsplit(",", 1)[0] + ",8"
    path.write_text("\n".join(lines) + "\n")
    result = analyse(plan, sensor, read_recording(path))
    assert result.rejected == {9: 5, 2: 3}
    assert "rejected near the ADC limits: step 2: 3, step 9: 5" in format_report(result)
    assert np.abs(result.fit_figures.max / result.fs).max() < 0.01  # the rail values did not enter the fit


def test_unsteady_tare_and_a_step_all_at_the_rail_are_refused(plan, sensor, true_map, synth):
    with pytest.raises(NotSteady, match=r"tare: the unloaded sensor is not steady: channel F\d std 0.0[6-9]"):
        analyse(plan, sensor, read_recording(synth(plan, sensor, *true_map, 0.08, name="noisy.csv")))
    a, f0 = true_map
    steps = [{"wrench": list(s.wrench), "validation": s.validation} for s in plan.steps]
    big = plan_from_dict({"name": "uarm-basic", "capture": {"adc_margin": 30000}, "steps": steps})
    with pytest.raises(FitError, match=r"step 1 .*all 200 samples are at or near the ADC limits"):
        analyse(big, sensor, read_recording(synth(plan, sensor, a, f0, NOISE)))


def test_k_fold_when_no_step_is_held_out(plan, sensor, true_map, synth):
    no_val = plan_from_dict({"name": "uarm-basic", "steps": [{"wrench": list(s.wrench)} for s in plan.steps]})
    result = analyse(no_val, sensor, read_recording(synth(no_val, sensor, *true_map, NOISE)))
    v = result.validation
    assert v.method == "k-fold over steps (k = 5)" and v.figures.samples == 42 * 200
    assert np.all(v.figures.rms < 1.2 * result.fit_figures.rms)  # fit error adds little: 7 params, 8200 rows

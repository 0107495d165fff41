"""The measuring session against a scripted sensor and operator: prompts, settling, redo, timeouts."""

import io

import numpy as np
import pytest

from rig.calibration.analysis import analyse
from rig.calibration.errors import NotSteady, RecordingError
from rig.calibration.plan import plan_from_dict
from rig.calibration.recording import read_recording
from rig.calibration.session import Aborted, Session, stdin_prompt
from rig.sensor.channels import ChannelScale

RATE = 1000.0


class FakeRig:
    """One DAQ sample per read: the applied wrench through a known map, noise, and a swing that decays."""

    def __init__(self, sensor, forward, noise=0.007, seed=0):
        self.scale = ChannelScale.from_config(sensor)
        self.forward, self.noise = forward, noise
        self.rng = np.random.default_rng(seed)
        self.wrench, self.swing, self.reads = np.zeros(6), 0.0, 0

    def apply(self, wrench, swing=0.0):
        self.wrench, self.swing = np.asarray(wrench, dtype=float), swing

    def read(self):
        self.reads += 1
        self.swing *= 0.995  # a hung mass settling: e-folds in 200 samples
        f = self.forward @ self.wrench + self.noise * self.rng.normal(size=6)
        f += self.swing * np.sin(self.reads * 0.3)
        return self.scale.to_counts(f)


def small_plan(**capture):
    steps = [{"mass": m, "direction": d, "at_mm": a} for m in (0.5,) for d in ("+X", "-Y", "+Z")
             for a in ([0, 0, 0], [0, 40, 0], [40, 0, 0], [0, 0, 40])]
    c = {"tare_samples": 100, "samples": 50, "steady_window": 40, "settle_timeout_s": 1.0} | capture
    return plan_from_dict({"name": "small", "capture": c, "steps": steps}, "small.yaml")


def operator(rig, answers=None, swing=0.0):
    """Applies each step's load when asked to; answers from a script keyed by (step, prompt kind)."""
    log = []

    def prompt(text, step):
        kind = "accept" if "Enter accepts" in text else "retry" if "r retries" in text else "load"
        log.append((step.number, kind))
        if kind == "load":
            rig.apply(step.wrench, swing)
        script = (answers or {}).get((step.number, kind))
        return script.pop(0) if script else ""

    return prompt, log


def test_session_records_every_step_and_the_fit_recovers_the_map(sensor, true_map, tmp_path):
    a, _ = true_map
    rig, plan = FakeRig(sensor, a), small_plan()
    prompt, log = operator(rig, swing=0.5)
    Session(plan, sensor, rig.read, prompt, RATE).run(tmp_path / "rec.csv")
    rec = read_recording(tmp_path / "rec.csv")
    assert sorted(rec.steps) == list(range(13)) and rec.steps[4].counts.shape == (50, 6)
    # each step was prompted, then accepted; the 0.5 N swing had to decay below 0.05 N before capture
    assert [k for k in log if k[1] == "load"] == [(i, "load") for i in range(13)]
    result = analyse(plan, sensor, rec)
    np.testing.assert_array_less(np.abs(result.fit.matrix - np.linalg.inv(a)), 5 * result.fit.matrix_std)


def test_redo_replaces_a_step(sensor, true_map, tmp_path):
    a, _ = true_map
    rig = FakeRig(sensor, a)
    prompt, log = operator(rig, answers={(3, "accept"): ["r", ""]})
    Session(small_plan(), sensor, rig.read, prompt, RATE).run(tmp_path / "rec.csv")
    assert log.count((3, "load")) == 2 and log.count((3, "accept")) == 2
    assert read_recording(tmp_path / "rec.csv").steps[3].counts.shape == (50, 6)  # once, not twice


def test_a_reading_that_never_settles_times_out_naming_the_step(sensor, true_map, tmp_path):
    a, _ = true_map
    rig = FakeRig(sensor, a)

    def prompt(text, step):
        rig.apply(step.wrench)
        if step.number == 2:
            rig.noise = 0.2  # something rubs against the fixture from step 2 on
        return ""

    with pytest.raises(NotSteady, match=r"step 2 \(hang 0.5 kg pulling \+X at \(0, 40, 0\) mm\): not steady "
                                        r"within 1 s: channel F\d std 0\.\d+ N > 0.05 N"):
        Session(small_plan(), sensor, rig.read, prompt, RATE).run(tmp_path / "rec.csv")
    # bounded in rig cycles: 100 tare + 40 + 50 for step 1, then 1 s at 1 kHz for step 2
    assert rig.reads <= 40 + 100 + 40 + 50 + 1000
    # what was accepted is on disk, and a fit from it is refused by step number
    rec = read_recording(tmp_path / "rec.csv")
    assert sorted(rec.steps) == [0, 1]
    with pytest.raises(RecordingError, match=r"step 2: no samples recorded"):
        analyse(small_plan(), sensor, rec)


def test_retry_after_a_timeout_and_quitting(sensor, true_map, tmp_path):
    a, _ = true_map
    rig = FakeRig(sensor, a, noise=0.2)
    calls = []

    def prompt(text, step):
        calls.append(text)
        if "r retries" in text:
            rig.noise = 0.007  # the operator steadies the fixture and retries
            return "r"
        return ""

    Session(small_plan(), sensor, rig.read, prompt, RATE).run(tmp_path / "rec.csv")
    assert sum("r retries" in c for c in calls) == 1
    prompt2, _ = operator(rig, answers={(5, "load"): ["q"]})
    with pytest.raises(Aborted, match=r"step 5 .*aborted by the operator"):
        Session(small_plan(), sensor, rig.read, prompt2, RATE).run(tmp_path / "rec2.csv")


def test_an_unsteady_tare_is_refused(sensor, true_map, tmp_path):
    a, _ = true_map
    rig = FakeRig(sensor, a)
    # steady while it settles (40 samples), then the 100 tare samples creep by 0.2 N: their halves' means
    # differ by 0.1 N (and their std is 0.2 / sqrt(12) = 0.058 N), both over the 0.05 N threshold
    drift = iter(np.concatenate((np.zeros(40), np.linspace(0, 0.2, 100))))

    def read():
        counts, sat = rig.read()
        return counts + int(next(drift, 0.2) / rig.scale.newton_per_count), sat

    prompt, _ = operator(rig)
    with pytest.raises(NotSteady, match=r"tare: .*drifts 0\.1\d* N > 0.05 N"):
        Session(small_plan(), sensor, read, prompt, RATE).run(tmp_path / "rec.csv")


def test_the_terminal_operator_and_end_of_input(sensor, true_map, tmp_path, monkeypatch, capsys):
    a, _ = true_map
    # Enter for the tare's prompt and for accepting it; then the input ends while step 1 is asked for
    monkeypatch.setattr("sys.stdin", io.StringIO("\n\n"))
    with pytest.raises(Aborted, match=r"step 1 \(hang 0.5 kg pulling \+X at \(0, 0, 0\) mm\): .*aborted"):
        Session(small_plan(), sensor, FakeRig(sensor, a).read, stdin_prompt, RATE).run(tmp_path / "rec.csv")
    shown = capsys.readouterr().out
    assert "remove every load, press Enter" in shown and "step 1/12: hang 0.5 kg pulling +X" in shown
    assert sorted(read_recording(tmp_path / "rec.csv").steps) == [0]

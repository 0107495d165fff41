"""`rig run` end to end on the simulated rig: the run folder is complete, reads back, and repeats."""

from __future__ import annotations

import json
import subprocess
import sys

import can
import numpy as np
import pytest
import yaml
from scipy.io import loadmat

from firmware_protocol.codec import decode
from rig.cli import main
from rig.config import ConfigError
from rig.experiment.runner import run_experiment
from rig.loading import load_config
from rig.runlog import RunFolder, read_samples

DURATION = 0.3  # s: 301 cycles, long enough to exercise every file, short enough for the suite
TORQUE_LSB = 1e-4  # N·m per bit of TORQUE_CMD


def _channel(request) -> str:
    return "exp-" + request.node.name.replace("[", "-").replace("]", "")


@pytest.fixture
def cfg(request):
    base = load_config()
    return base.model_copy(update={"bus": base.bus.model_copy(update={
        "can": base.bus.can.model_copy(update={"channel": _channel(request)})})})


def test_cli_run_writes_a_complete_folder(tmp_path, capsys):
    code = main(["run", "--controller", "nom", "--out", str(tmp_path), "--duration", str(DURATION)])
    out = capsys.readouterr().out
    assert code == 0, out
    (folder,) = list(tmp_path.iterdir())
    assert f"run folder: {folder}" in out and "Nominal" in out
    for name in (RunFolder.SAMPLES, RunFolder.MAT, RunFolder.TRACE, RunFolder.META, RunFolder.METRICS,
                 RunFolder.STOP, RunFolder.CATALOGUE):
        assert (folder / name).is_file(), name
    cols = read_samples(folder / RunFolder.SAMPLES)
    n = int(round(DURATION * 1000)) + 1
    assert len(cols["t"]) == n
    np.testing.assert_allclose(np.diff(cols["t"]), 1e-3, rtol=1e-9)  # lockstep: t = k * period
    mat = loadmat(folder / RunFolder.MAT)
    np.testing.assert_array_equal(mat["tau1"].ravel(), cols["tau1"])
    meta = yaml.safe_load((folder / RunFolder.META).read_text())
    assert meta["controller"] == "nom" and meta["backend"] == "sim"
    assert meta["config"]["control"]["controller"] == "nom"  # the resolved config, not the file's
    stop = json.loads((folder / RunFolder.STOP).read_text())
    assert stop["ok"] and stop["cycle"] == n - 1  # the index of the last cycle, as a trip names its own
    metrics = json.loads((folder / RunFolder.METRICS).read_text())
    assert metrics["cycles"] == n and metrics["missing_frames"] == 0


def test_bus_trace_reads_back_and_matches_the_samples(tmp_path, cfg):
    result = run_experiment(cfg, controller="fs1", out=tmp_path, duration=DURATION)
    folder = result.folder
    frames = list(can.LogReader(str(folder / RunFolder.TRACE)))
    torques = [decode(m.arbitration_id, bytes(m.data)) for m in frames if m.arbitration_id == 0x100]
    cols = read_samples(folder / RunFolder.SAMPLES)
    # One command per cycle, then the safe state's zero torque at deactivate.
    assert len(torques) == len(cols["t"]) + 1
    sent = np.array([[m.torque_1, m.torque_2, m.torque_3] for m in torques])
    assert sent[-1].tolist() == [0.0, 0.0, 0.0]
    sent = sent[:-1]
    logged = np.column_stack([cols["tau1"], cols["tau2"], cols["tau3"]])
    # The wire rounds each torque to the nearest 0.1 mN·m.
    np.testing.assert_allclose(sent, logged, atol=TORQUE_LSB / 2 + 1e-12)
    # Stock cantools decodes the trace with the run's expanded catalogue.
    with open(folder / RunFolder.TRACE, "rb") as log:
        proc = subprocess.run(
            [sys.executable, "-m", "cantools", "decode", "--single-line", str(folder / RunFolder.CATALOGUE)],
            stdin=log, capture_output=True, timeout=120, check=True,
        )
    lines = proc.stdout.decode().splitlines()
    assert len(lines) == len(frames)
    assert not [line for line in lines if "Unknown frame id" in line]
    assert sum("ENC_STATE_2(" in line for line in lines) == len(cols["t"])


def test_same_seed_same_samples_other_seed_other_noise(tmp_path, cfg):
    runs = [run_experiment(cfg, controller="fs1", out=tmp_path / str(i), seed=s, duration=DURATION)
            for i, s in enumerate((3, 3, 4))]
    a, b, c = (read_samples(r.folder / RunFolder.SAMPLES) for r in runs)
    timing = {"compute_us", "overrun"}
    for key in a:
        if key not in timing:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert not np.array_equal(a["Fx"], c["Fx"])  # the DAQ's noise follows the seed


def test_paced_run_is_the_lockstep_run_at_wall_clock_speed(tmp_path, cfg):
    """--pace changes when the cycles run, not what they compute: the same samples as lockstep (the loop's
    own timing columns aside), and the run takes at least its simulated duration of wall time."""
    import time

    fast = run_experiment(cfg, controller="fs1", out=tmp_path / "fast", seed=3, duration=DURATION)
    start = time.monotonic()
    paced = run_experiment(cfg, controller="fs1", out=tmp_path / "paced", seed=3, duration=DURATION,
                           pace=True)
    assert time.monotonic() - start >= DURATION  # a lower bound only: a slow machine takes longer
    a, b = (read_samples(r.folder / RunFolder.SAMPLES) for r in (fast, paced))
    for key in a:
        if key not in {"compute_us", "overrun"}:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_pace_is_refused_on_the_real_rig(tmp_path, cfg):
    with pytest.raises(ConfigError, match="--pace"):
        run_experiment(cfg, backend="rig", out=tmp_path, pace=True)


def test_bad_config_is_one_line_not_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(load_config.__module__ and (tmp_path / "x").as_posix())  # not a mapping
    code = main(["run", "--config", str(bad), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "expected a mapping" in err and "Traceback" not in err


@pytest.mark.parametrize("forced", [False, True])
def test_meta_names_the_core_of_each_part_that_ran(tmp_path, forced):
    """meta.yaml's cores: the host kernel, the HAL's data path, the text writers, the supervisor's screen,
    the serial framing and the simulated rig, as they ran (a process of its own: UARM_PURE_PYTHON is read
    once, when firmware_protocol.cores is imported)."""
    import os

    from firmware_protocol import cores as registry

    env = {k: v for k, v in os.environ.items() if k != registry.ENV}
    if forced:
        env[registry.ENV] = "1"
    code = ("import sys; from rig.cli import main; sys.exit(main(['run', '--controller', 'nom', '--out', "
            f"{str(tmp_path)!r}, '--duration', '0.02']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    (folder,) = list(tmp_path.iterdir())
    cores = yaml.safe_load((folder / RunFolder.META).read_text())["cores"]
    assert set(cores) == set(registry.COMPONENTS)
    if forced:
        assert all(v == f"python ({registry.ENV} is set)" for v in cores.values()), cores
    else:
        for part in ("host", "hal", "safety", "framing", "text"):
            want = "compiled" if registry.built(part) else "python"
            assert cores[part].startswith(want), (part, cores[part])

"""The lab's first day against `rig sim-serve` as the rig (issue 21): the drives power up counting from
zero, `rig home` zeroes them, a power cycle makes the zero file stale, homing needs a still arm.

Every command is a process of its own, as in the lab: the server, each `rig home`, each `rig run`."""

import json
import subprocess
import sys
import threading

import pytest
import yaml

from rig.config import DEFAULT_CONFIG
from rig.experiment.approach import APPROACH, EXPERIMENT
from rig.homing.home import OffRule, home
from rig.homing.still import NotStill
from rig.loading import config_from_dict
from rig.model.rule_pose import pose_at
from rig.runlog import RunFolder, read_samples
from sim_backend.attach.serial import SerialAttachment

CLI = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
RUN_S = 120.0  # bounds a command that would otherwise hang; each takes a few seconds (Python's start)


def _served(tmp_path, **changes) -> dict:
    data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    # 50 Hz and 10 late cycles allowed: a wall-clock host across processes on a loaded 2-core machine keeps
    # that pace (tests/sim/test_wall_watchdog.py)
    data["timing"]["rate_hz"] = 50.0
    data["safety"].update(overrun_cycles=10, overrun_window=[40, 50])
    for joint in data["joints"]:
        joint["motor"]["watchdog_s"] = 0.5  # longer than safety.missing_cycles at 50 Hz (100 ms)
    data["plant"]["power_up"] = "start"
    data["homing"] = {"zero_file": str(tmp_path / "zero.yaml"), **changes}
    return data


def _rig(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=RUN_S,
                          stdin=subprocess.DEVNULL)


def test_home_then_run_and_a_power_cycle_makes_the_zero_file_stale(tmp_path, sim_server):
    served = tmp_path / "served.yaml"
    served.write_text(yaml.safe_dump(_served(tmp_path)))
    host = tmp_path / "host.yaml"
    server = sim_server("--attach", "serial", "--line", "tcp", "--config", str(served), "--stdin-events",
                        "--write-config", str(host))
    run = ("run", "--backend", "rig", "--config", str(host), "--controller", "nom", "--duration", "0.5",
           "--out", str(tmp_path / "runs"))
    unhomed = _rig(*run)
    assert unhomed.returncode == 2 and "no such file: home the arm first" in unhomed.stderr, unhomed.stderr
    homed = _rig("home", "--backend", "rig", "--config", str(host), "--at", "start")
    assert homed.returncode == 0, homed.stderr
    zero = yaml.safe_load((tmp_path / "zero.yaml").read_text())
    assert zero["boots"] == {"joint1": 1, "joint2": 1, "joint3": 1, "daq": 1}
    first = _rig(*run)
    assert first.returncode == 0, first.stderr
    assert "boot 2" in server.event("power-cycle", "sim-serve: power cycled")
    stale = _rig(*run)
    assert stale.returncode == 1 and "powered up since homing" in stale.stderr, stale.stderr
    assert "run rig home" in stale.stderr
    server.event("place start", "sim-serve: arm placed at start")  # the operator puts it on the mark
    assert _rig("home", "--backend", "rig", "--config", str(host), "--at", "start").returncode == 0
    again = _rig(*run)
    assert again.returncode == 0, again.stderr
    code, _, err = server.stop()
    assert code == 0, err


def test_homing_refuses_an_arm_that_moves(tmp_path):
    """A hand moving the arm along the rule while rig home waits: no zero file, the joint and its counts
    named. The hand moves it 1 mm every 5 ms, hundreds of counts each time, far above still_counts."""
    data = _served(tmp_path, still_timeout_s=1.0)
    cfg = config_from_dict(data, "test")
    sim = SerialAttachment(cfg, line="tcp")
    sim.start()
    stop = threading.Event()

    def hand() -> None:
        k = 0
        while not stop.wait(0.005):
            k += 1
            sim.place(0.001 * (k % 50))

    mover = threading.Thread(target=hand, daemon=True)
    try:
        host = config_from_dict({**data, **sim.connection()}, "host")
        mover.start()
        with pytest.raises(NotStill, match=r"the arm is not still: joint\d moved by \d+ counts"):
            home(host, "start", backend="rig")
    finally:
        stop.set()
        mover.join(5.0)
        sim.stop()
    assert not (tmp_path / "zero.yaml").exists()


def test_a_jig_that_puts_the_tip_off_the_rule_is_refused(tmp_path):
    cfg = config_from_dict(_served(tmp_path), "test")
    with pytest.raises(OffRule, match=r"mm off the rule \(at most 2.00 mm"):
        home(cfg, (40.0, 30.0, -50.0), backend="sim")
    assert not (tmp_path / "zero.yaml").exists()


def test_a_lockstep_rig_that_powers_up_elsewhere_needs_homing(tmp_path):
    """plant.power_up names a pose: rig run --backend sim refuses before any folder, as the real rig."""
    served = tmp_path / "c.yaml"
    served.write_text(yaml.safe_dump({**_served(tmp_path), "homing": {}}))
    done = _rig("run", "--config", str(served), "--out", str(tmp_path / "runs"))
    assert done.returncode == 2 and "name homing.zero_file and run rig home" in done.stderr, done.stderr
    assert not (tmp_path / "runs").exists()


def test_two_runs_in_a_row_the_second_approaches_from_the_end(tmp_path, sim_server):
    """The issue's first test: against one persisting rig sim-serve, the first run starts at the start,
    the second where the first left the arm (the end), approaches, and gives the same Table 4 indices."""
    served = tmp_path / "served.yaml"
    served.write_text(yaml.safe_dump(_served(tmp_path)))
    host = tmp_path / "host.yaml"
    server = sim_server("--attach", "serial", "--line", "tcp", "--config", str(served), "--watchdog", "sync",
                        "--write-config", str(host))
    assert _rig("home", "--config", str(host), "--at", "start").returncode == 0
    folders = []
    for name in ("first", "second"):
        done = _rig("run", "--backend", "rig", "--config", str(host), "--controller", "nom",
                    "--out", str(tmp_path / name))
        assert done.returncode == 0, done.stderr
        (folder,) = (tmp_path / name).iterdir()
        folders.append(folder)
    code, _, err = server.stop()
    assert code == 0, err
    first, second = (read_samples(f / RunFolder.SAMPLES) for f in folders)
    assert (first["phase"] == EXPERIMENT).all()  # from the start: no approach
    assert (second["phase"] == APPROACH).any() and (second["t"][second["phase"] != EXPERIMENT] < 0).all()
    end = pose_at(config_from_dict(_served(tmp_path), "t"), "end")
    assert abs(second["q1"][0] - end[0]) < 0.01  # it began where the first run ended (0.6 deg)
    a, b = (json.loads((f / RunFolder.METRICS).read_text()) for f in folders)
    # The wall clock paces both (50 Hz, a loaded machine: dt jitters by ms), and the second starts settled
    # within settle_position_rad of the start: 10 % (lockstep measured 1 % for the start alone).
    for key in ("L2_rad", "E_tau_Nms", "E_lambda"):
        assert b[key] == pytest.approx(a[key], rel=0.10), key


def test_jog_then_a_run_that_may_not_approach(tmp_path, sim_server):
    """rig jog --to moves the persisting rig's arm; --no-approach refuses a pose off the start and runs
    once jog brought it back."""
    served = tmp_path / "served.yaml"
    served.write_text(yaml.safe_dump(_served(tmp_path)))
    host = tmp_path / "host.yaml"
    sim_server("--attach", "serial", "--line", "tcp", "--config", str(served), "--write-config", str(host))
    assert _rig("home", "--config", str(host), "--at", "start").returncode == 0
    away = _rig("jog", "--config", str(host), "--to", "120")
    assert away.returncode == 0, away.stderr
    # settled within approach.settle_position_rad (5 mrad of q1): about 2.5 mm at the tip, 0.5 m out
    reached = float(away.stdout.split(" to ")[1].split(" mm")[0])
    assert abs(reached - 120.0) <= 3.0, away.stdout
    run = ("run", "--backend", "rig", "--config", str(host), "--controller", "nom", "--duration", "0.5",
           "--no-approach", "--out", str(tmp_path / "runs"))
    refused = _rig(*run)
    assert refused.returncode == 1 and "approach.enabled is false" in refused.stderr, refused.stderr
    assert _rig("jog", "--config", str(host), "--to", "start").returncode == 0
    done = _rig(*run)
    assert done.returncode == 0, done.stderr


def test_a_real_backend_run_naming_no_zero_file_is_refused_by_drives_that_count_from_power_up(
        tmp_path, sim_server):
    """HEARTBEAT.boot 1-255 says a drive's counts start where it powered up; with no homing.zero_file the
    run refuses before the drives are enabled. (The simulator's factory state reports boot 0, absolute.)"""
    served = tmp_path / "served.yaml"
    served.write_text(yaml.safe_dump(_served(tmp_path)))
    host = tmp_path / "host.yaml"
    sim_server("--attach", "serial", "--line", "tcp", "--config", str(served), "--write-config", str(host))
    data = yaml.safe_load(host.read_text())
    data["homing"] = {"zero_file": None}  # the lab forgot it
    host.write_text(yaml.safe_dump(data))
    refused = _rig("run", "--backend", "rig", "--config", str(host), "--controller", "nom",
                   "--duration", "0.5", "--out", str(tmp_path / "runs"))
    assert refused.returncode == 1, refused.stderr
    assert "none named, and the drives count from where they powered up (joint1 (boot 1)" in refused.stderr
    assert "run rig home" in refused.stderr and "Traceback" not in refused.stderr

"""The dashboard driven headless by Textual's pilot against replayed simulated runs: what it shows at
given cycles, the trip line, and the e-stop key."""

from __future__ import annotations

import asyncio
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import yaml

from rig.monitor.app import MonitorApp
from rig.monitor.source import RunSource
from rig.runlog import RunFolder

SIZE = (200, 70)


def _drive(app: MonitorApp, steps):
    """Run the app headless; each step is (action(app), check(app)) after a redraw."""

    async def main():
        async with app.run_test(size=SIZE) as pilot:
            for action, check in steps:
                await action(pilot) if asyncio.iscoroutinefunction(action) else action(pilot)
                app.tick()
                await pilot.pause()
                check(app)

    asyncio.run(main())


def _row(replay, k: int) -> dict[str, float]:
    return dict(zip(replay.names, replay.data[k], strict=True))


def _cell(text: str, label: str) -> list[str]:
    """The cells of the table row that starts with `label`."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.replace("┃", "│").split("│")]
        if len(cells) > 2 and cells[1] == label:
            return cells[1:-1]
    raise AssertionError(f"no row {label!r} in:\n{text}")


def test_shows_the_cycle_joint_angles_and_limits_as_the_run_grows(clean_run, replay):
    from .conftest import OLD_RECORD

    r = replay(clean_run, drop=OLD_RECORD)  # a record of today's columns before the drive flags
    shown = {}

    def at(k):
        def grow(pilot):
            r.upto(k)

        def check(app):
            loop, joints = app.panel_text("loop"), app.panel_text("joints")
            row = _row(r, k - 1)
            assert f"cycle {k - 1} " in loop and "RUNNING" in loop
            cells = _cell(joints, "joint1")
            # shown to 3 decimals of a degree: the row's q1 in degrees, rounded the same way
            assert cells[1] == f"{math.degrees(row['q1']):+.3f}"
            assert cells[2] == f"{math.degrees(row['qd1']):+.3f}"
            assert cells[4] == f"{row['tau1']:+.3f} / 1.000"  # safety.torque_limits of configs/uarm.yaml
            assert cells[5].endswith("/ 5.000")  # safety.tracking_error_limit_deg
            assert "EN n/a" in cells[6]  # a record without the drive columns: n/a, not a guess
            shown[k] = cells[1]

        return grow, check

    _drive(MonitorApp(RunSource(r.path), refresh_s=60), [at(50), at(200)])
    assert shown[50] != shown[200]  # the arm moved between the two cycles, and the screen followed


def test_a_trip_shows_its_line_and_the_faulted_node(fault_run, replay):
    r = replay(fault_run)
    stop = (fault_run / RunFolder.STOP).read_text()

    def before(pilot):
        r.upto(90)

    def running(app):
        loop = app.panel_text("loop")
        assert "RUNNING" in loop and "cycle 89 " in loop
        assert _cell(app.panel_text("nodes"), "2")[2] == "operational"

    def end(pilot):
        r.finish()

    def tripped(app):
        loop, nodes = app.panel_text("loop", 300), app.panel_text("nodes")
        assert "TRIPPED" in loop
        assert "FAULT frame: joint2 (node 2) fault OVERCURRENT" in loop and "check node_fault" in loop
        assert "cycle 99" in loop and '"check": "node_fault"' in stop
        cells = _cell(nodes, "2")
        assert cells[2] == "fault" and "overcurrent" in cells[7]
        assert _cell(nodes, "1")[2] == "operational"  # only the faulted node reads fault

    _drive(MonitorApp(RunSource(r.path), refresh_s=60), [(before, running), (end, tripped)])


def test_record_columns_the_lead_adds_are_shown_when_present(clean_run, replay):
    n = len(np.genfromtxt(clean_run / RunFolder.SAMPLES, delimiter=",", names=True))
    extra = {f"drive_enabled{i}": np.ones(n) for i in (1, 2, 3)}
    extra |= {f"drive_brake{i}": np.zeros(n) for i in (1, 2, 3)}
    extra |= {f"drive_fault{i}": np.zeros(n) for i in (1, 2, 3)}
    extra |= {f"drive_watchdog{i}": np.zeros(n) for i in (1, 2, 3)}
    extra["drive_fault2"] = (np.arange(n) >= 100).astype(float)
    extra["heartbeat_age2"] = np.full(n, 0.4)  # past safety.heartbeat_timeout_s = 0.35
    r = replay(clean_run, extra)

    def grow(pilot):
        r.upto(150)

    def check(app):
        joints, nodes = app.panel_text("joints"), app.panel_text("nodes")
        assert _cell(joints, "joint1")[6] == "EN"
        assert _cell(joints, "joint2")[6] == "EN FLT"
        assert _cell(nodes, "2")[3] == "0.400 / 0.350"  # the loop's own heartbeat age, not the trace's

    _drive(MonitorApp(RunSource(r.path), refresh_s=60), [(grow, check)])


def _with_pid(folder, pid: int | None) -> None:
    meta = yaml.safe_load((folder / RunFolder.META).read_text())
    if pid is None:
        meta.pop("pid", None)
    else:
        meta["pid"] = pid
    (folder / RunFolder.META).write_text(yaml.safe_dump(meta))


CHILD = """
import signal, sys
got = []
signal.signal(signal.SIGUSR1, lambda *a: got.append(1))
print("ready", flush=True)
while not got:
    signal.pause()
sys.exit(42)
"""


def test_e_sends_sigusr1_to_the_pid_in_meta(clean_run, replay):
    child = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        r = replay(clean_run)
        _with_pid(r.path, child.pid)

        async def press(pilot):
            await pilot.press("e")

        def sent(app):
            assert app.estop_sent == f"e-stop sent: SIGUSR1 to pid {child.pid}"

        _drive(MonitorApp(RunSource(r.path), refresh_s=60), [(lambda p: r.upto(10), lambda a: None),
                                                               (press, sent)])
        assert child.wait(timeout=10) == 42  # the child's SIGUSR1 handler ran
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(timeout=10)


def test_e_without_a_pid_says_the_e_stop_is_unavailable(clean_run, replay):
    r = replay(clean_run)
    _with_pid(r.path, None)

    async def press(pilot):
        await pilot.press("e")

    def refused(app):
        assert app.estop_sent.startswith("e-stop unavailable: the run's meta.yaml names no pid")

    _drive(MonitorApp(RunSource(r.path), refresh_s=60), [(press, refused)])


def test_a_folder_without_samples_bin_is_followed_through_samples_csv(clean_run, tmp_path):
    import shutil

    old = tmp_path / "old"
    old.mkdir()
    for name in (RunFolder.META, RunFolder.SAMPLES, RunFolder.STOP, RunFolder.TRACE):
        shutil.copy(clean_run / name, old / name)
    src = RunSource(old)
    assert src.poll() == 301 and src.value("cycle") == 300
    assert src.status() == ("completed", "completed")


def test_the_runners_own_record_is_followed(clean_run):
    """The folder exactly as run_experiment left it: samples.bin with the drive and heartbeat columns."""
    if not (clean_run / "samples.bin").is_file():
        import pytest

        pytest.skip("this runner writes no samples.bin")
    src = RunSource(clean_run)
    assert src.poll() == 301 and src.value("cycle") == 300
    assert src.units["t"] == "s" and src.units["q1"] == "rad"
    app = MonitorApp(src, refresh_s=60)

    def check(a):
        joints, nodes = a.panel_text("joints"), a.panel_text("nodes")
        assert _cell(joints, "joint1")[6] == "EN"  # drive_enabled1 = 1, no brake, fault or watchdog
        age = src.value("heartbeat_age1")
        assert age is not None and _cell(nodes, "1")[3] == f"{age:.3f} / 0.350"

    _drive(app, [(lambda p: None, check)])


def test_a_run_whose_process_died_without_stop_json_says_so(clean_run, replay):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait(timeout=10)
    r = replay(clean_run)
    _with_pid(r.path, dead.pid)
    r.upto(20)
    src = RunSource(r.path)
    src.poll()
    deadline = time.monotonic() + 5
    while src.alive() and time.monotonic() < deadline:  # reaped above; the kernel has freed the pid
        time.sleep(0.01)
    state, line = src.status()
    assert state == "gone" and str(dead.pid) in line and os.path.exists(r.path / "samples.bin")



def test_e_stops_a_real_rig_run_through_its_pid(tmp_path):
    """End to end once the runner writes its pid into meta.yaml: `rig run` in its own process, the
    monitor attached to its folder, `e`, and the run stops with the operator e-stop.

    The run is paced (--pace): 30 s of wall time whatever the machine's speed, so the key always lands in
    its loop; in plain lockstep a fast machine finished the run before the key came."""
    import glob

    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, "run", "--pace", "--duration", "30",
                             "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 60
        metas: list[str] = []
        while not metas and time.monotonic() < end and proc.poll() is None:
            metas = glob.glob(str(tmp_path / "*" / RunFolder.META))
            time.sleep(0.05)
        assert metas, "the run wrote no meta.yaml within 60 s"
        folder = os.path.dirname(metas[0])
        if "pid" not in (yaml.safe_load(open(metas[0])) or {}):
            import pytest

            pytest.skip("the runner does not write its pid into meta.yaml yet (the lead adds it)")
        src = RunSource(folder)
        app = MonitorApp(src, refresh_s=60)

        def started(pilot):
            deadline = time.monotonic() + 60
            while src.poll() == 0 and src.rows == 0 and time.monotonic() < deadline:
                time.sleep(0.05)

        async def press(pilot):
            await pilot.press("e")

        def sent(a):
            assert a.estop_sent == f"e-stop sent: SIGUSR1 to pid {proc.pid}"

        _drive(app, [(started, lambda a: None), (press, sent)])
        assert proc.wait(timeout=60) == 1
        stop = json.loads(open(os.path.join(folder, RunFolder.STOP)).read())
        assert stop["check"] == "operator_estop"
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=30)

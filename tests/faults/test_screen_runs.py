"""Every fault scenario as a whole closed-loop run, with the compiled safety screen and with the Python checks
alone: the same stop (check, message, value, limit, cycle), the same samples, the same frames to the nodes.

The runner makes its Supervisor(cfg); here it makes Supervisor(cfg, core=...) instead, everything else
(the host kernel, the HAL, the simulated rig) is the same automatic choice in both runs, so any difference
is the screen's. The screened run must also have cleared the cycles where nothing was wrong (else the
comparison would hold for a screen that clears nothing).
"""

from __future__ import annotations

import numpy as np
import pytest

import rig.experiment.runner as runner
from firmware_protocol import cores
from rig.config.faults import FAULT_KINDS
from rig.experiment.row import LOOP_FIELDS
from rig.loading import with_faults
from rig.runlog import RunFolder, read_samples
from rig.safety import Supervisor

pytestmark = pytest.mark.skipif(not cores.built("safety"), reason="the compiled screen is not built")

AFTER = 0.2  # s: the faults start once the run is well under way
DURATION = 0.8  # s: long enough for the slowest detection (a lost heartbeat, ~0.45 s)
SCENARIOS = {
    "none": [],
    "drop_node": [f"drop:node=joint2,after={AFTER}"],
    "drop_1pc": ["drop:rate=0.01"],
    "delay": [f"delay:node=joint1,frame=ENC_STATE,cycles=3,after={AFTER}"],
    "duplicate": ["duplicate:rate=1"],
    "reorder": ["reorder:rate=1"],
    "silent": [f"silent:node=daq,after={AFTER}"],
    "heartbeat": [f"drop:node=joint3,frame=HEARTBEAT,after={AFTER}"],
    "encoder_jump": [f"encoder_jump:node=joint1,counts=60000,after={AFTER}"],
    "sensor_stuck": [f"sensor_stuck:channel=4,after={AFTER}"],
    "sensor_saturated": [f"sensor_saturated:channel=3,after={AFTER}"],
    "drive_fault": [f"drive_fault:node=joint2,code=overcurrent,after={AFTER}"],
    "bus_off": [f"bus_off:after={AFTER}"],
    "estop": [f"estop:node=daq,source=button,after={AFTER}"],
}
# corrupt acts on the serial framing only (tests/faults/test_serial_corrupt.py): to the host it is a frame
# the CRC dropped, which drop_* covers here.
SERIAL_ONLY = {"corrupt"}


def test_the_scenarios_cover_every_fault_kind():
    covered = {f.split(":")[0] for faults in SCENARIOS.values() for f in faults}
    assert covered | SERIAL_ONLY == set(FAULT_KINDS)


def _run(cfg, faults, out, monkeypatch, core):
    made = []

    def supervisor(c):
        made.append(Supervisor(c, core=core))
        return made[-1]

    monkeypatch.setattr(runner, "Supervisor", supervisor)
    result = runner.run_experiment(with_faults(cfg, faults), controller="fs1", backend="sim", out=out,
                                   exact_out=True, duration=DURATION)
    (sup,) = made
    assert sup.core.startswith(core)
    return result, sup


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_a_run_with_the_screen_is_the_run_without_it(run_cfg, tmp_path, captured_sim, monkeypatch, scenario):
    faults = SCENARIOS[scenario]
    screened, sup = _run(run_cfg, faults, tmp_path / "screened", monkeypatch, "compiled")
    python, ref = _run(run_cfg, faults, tmp_path / "python", monkeypatch, "python")
    assert repr(screened.stop) == repr(python.stop)
    assert (screened.cycles, sup.clamps, repr(sup.tripped)) == (python.cycles, ref.clamps, repr(ref.tripped))
    a, b = (read_samples(r.folder / RunFolder.SAMPLES) for r in (screened, python))
    assert a.keys() == b.keys()
    for name in a.keys() - set(LOOP_FIELDS):  # the loop's own fields are wall-clock timings
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert len(captured_sim) == 2
    heard = [list(sim.rig.faults.received) for sim in captured_sim]
    assert [(fid, data) for _, fid, data in heard[0]] == [(fid, data) for _, fid, data in heard[1]]
    # What the screen must have cleared: every cycle before the fault acts (host cycle round(t / period) - 1
    # is the first that sees it), and in a run with random faults every cycle but those with a missing
    # frame and the one after each (a run of misses is reset by the Python path).
    cleared = sup._screen.cleared_states
    if any("after=" in f for f in faults):
        assert cleared >= round(AFTER * run_cfg.timing.rate_hz) - 1, cleared
    else:
        gaps = int(np.count_nonzero(a["missing"]))
        assert cleared >= screened.cycles - 2 * gaps, (cleared, screened.cycles, gaps)

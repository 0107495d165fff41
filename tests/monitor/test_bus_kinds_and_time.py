"""The monitor's bus figures (issue 25 item 5): a finished lockstep folder reads frames/s and load in the
run's own time (its bus.log's wall stamps came many times faster than real time), and a DAQ node is
labelled DAQ from the config, or from what it sends, never JOINT for its heartbeats alone."""

from __future__ import annotations

import numpy as np

from firmware_protocol.codec import NodeState, encode, messages
from rig.cli import main
from rig.monitor.busstats import BusStats
from rig.monitor.source import RunSource


def _feed(stats: BusStats, msgs, t0: float = 0.0, dt: float = 1e-6) -> None:
    for k, m in enumerate(msgs):
        fid, data = encode(m)
        stats.feed(t0 + k * dt, fid, data)


def _daq_a(node: int, counter: int):
    fields = {f: 0 for f in messages.DAQ_A._fields if f not in ("node", "counter")}
    return messages.DAQ_A(node=node, counter=counter, **fields)


def test_a_daq_node_is_named_by_the_config_or_by_its_own_frames():
    heartbeat = messages.HEARTBEAT(node=4, state=NodeState.READY, counter=1)
    told = BusStats(kinds={1: "JOINT", 4: "DAQ"})
    _feed(told, [heartbeat])
    assert told.nodes[4].kind == "DAQ"  # before any DAQ frame: the config says so
    guessed = BusStats()
    _feed(guessed, [heartbeat])
    assert guessed.nodes[4].kind == "?"  # HEARTBEAT comes from joints and the DAQ alike
    _feed(guessed, [messages.SYNC(counter=0), _daq_a(4, 0)])
    assert guessed.nodes[4].kind == "DAQ"


def test_with_a_period_frames_are_timed_by_the_sync_count():
    """2000 cycles of SYNC + 3 answers stamped 1 µs apart (a lockstep run's wall stamps): over the last
    1 s window of run time (1000 SYNC periods) that is 4 frames a cycle, 4000 frames/s."""
    stats = BusStats(period=1e-3, bitrate=1e6)
    msgs = []
    for k in range(2000):
        enc = [messages.ENC_STATE(node=n, count=0, enabled=True, brake_engaged=False, fault=False,
                                  watchdog_tripped=False, counter=k % 16) for n in (1, 2, 3)]
        msgs += [messages.SYNC(counter=k % 16), *enc]
    _feed(stats, msgs)
    assert stats.now == 1999e-3  # the last SYNC's t
    assert stats.rate() == 4000.0  # the window holds SYNCs 1000..1999 exactly, 4 frames each
    wall = BusStats(bitrate=1e6)
    _feed(wall, msgs)
    assert wall.rate() == len(msgs)  # the old reading: every frame within one second of wall stamps


def test_a_finished_lockstep_folder_reads_a_real_bus_load(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path), "--duration", "1.5", "--outputs", "trace"]) == 0
    capsys.readouterr()
    (folder,) = list(tmp_path.iterdir())
    src = RunSource(folder)
    for _ in range(100):  # a finished folder: each poll reads more, until nothing is new
        if src.poll() == 0 and src.stop is not None and src.bus.syncs >= 1501:
            break
    assert src.bus.syncs >= 1501
    # A cycle is SYNC, TORQUE_CMD, 3 ENC_STATE, DAQ_A, DAQ_B (7 frames) plus heartbeats (5 nodes at
    # 10 Hz: 0.05 a cycle): 7050 frames/s in the run's time; the bound leaves room for the start-up's
    # frames in the window and a fault-free run's occasional extra, not for the ~20x of wall stamps.
    assert 6500 <= src.bus.rate() <= 7600
    load = src.bus.load()
    assert load is not None and 0.3 < load < 1.0  # 1 Mbit/s; 7 frames of <= 8 bytes a ms
    kinds = {n: st.kind for n, st in src.bus.nodes.items()}
    assert kinds == {1: "JOINT", 2: "JOINT", 3: "JOINT", 4: "DAQ"}


def test_a_sparkline_says_its_scale():
    """The blocks run from the lowest bucket mean to the highest; the scale column names both (issue 25
    item 5: an autoscaled sparkline without its scale says nothing about size)."""
    import numpy as np

    from rig.monitor.view import sparkline, sparkline_scale

    values = np.linspace(-2.0, 6.0, 400)  # 40 buckets of 10: means -1.9 .. 5.9
    line = sparkline(values, 40)
    assert line[0] == "▁" and line[-1] == "█"
    assert sparkline_scale(values, 40) == f"{values[:10].mean():.3g} .. {values[-10:].mean():.3g}"
    assert sparkline_scale(np.full(5, np.nan)) == sparkline_scale(None) == "n/a"


def test_the_plots_panel_shows_each_scale(tmp_path, capsys):
    from rig.monitor.view import plain, plots_panel

    assert main(["run", "--out", str(tmp_path), "--duration", "0.3", "--outputs", "none"]) == 0
    capsys.readouterr()
    (folder,) = list(tmp_path.iterdir())
    src = RunSource(folder, window_s=1.0)
    while src.poll():
        pass
    text = plain(plots_panel(src, width=20), width=160)
    assert "scale (low .. high)" in text
    tau = src.series("tau1")
    rows = [line for line in text.splitlines() if "tau1_Nm" in line]
    assert len(rows) == 1 and " .. " in rows[0]
    lo = float(rows[0].split("│")[3].split("..")[0])
    assert lo >= float(np.min(tau)) - 1e-3 * max(1.0, abs(float(np.min(tau))))  # 3 significant digits

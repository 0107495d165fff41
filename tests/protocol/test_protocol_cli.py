"""rig bus-load and rig protocol through the real CLI entry point: output and exit codes."""

from __future__ import annotations

from rig.cli import main


def test_bus_load_default_fits(capsys):
    assert main(["bus-load"]) == 0
    out = capsys.readouterr().out
    assert "72.8 %" in out and "ENC_STATE" in out and "1,000 bit times" in out
    for name in ("SYNC", "TORQUE_CMD", "DAQ_A", "DAQ_B", "HEARTBEAT"):
        assert name in out


def test_bus_load_over_the_ceiling_exits_2_with_a_reason(capsys):
    assert main(["bus-load", "--rate", "2000"]) == 2
    captured = capsys.readouterr()
    assert "145.3 %" in captured.out
    assert "over the ceiling of 80 %" in captured.err and "at most 1,099 Hz" in captured.err


def test_bus_load_options_override_the_config(capsys):
    assert main(["bus-load", "--rate", "1000", "--ceiling", "0.7"]) == 2  # 72.8 % > 70 %
    assert main(["bus-load", "--bitrate", "500000", "--rate", "500"]) == 0
    assert main(["bus-load", "--joints", "2"]) == 0
    assert "2 joint node(s)" in capsys.readouterr().out


def test_bus_load_fd(capsys):
    assert main(["bus-load", "--fd", "--rate", "1400"]) == 0
    out = capsys.readouterr().out
    assert "CAN FD, data phase at 2,000,000 bit/s" in out
    assert main(["bus-load", "--fd", "--data-bitrate", "5000000", "--rate", "2200"]) == 0


def test_bus_load_bad_input_is_one_line(capsys):
    assert main(["bus-load", "--joints", "4"]) == 2
    assert "TORQUE_CMD carries 3 joints" in capsys.readouterr().err
    assert main(["bus-load", "--ceiling", "1.5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ceiling" in err


def test_protocol_frames(capsys):
    assert main(["protocol", "frames"]) == 0
    out = capsys.readouterr().out
    assert "ENC_STATE   0x180+node (1..31)" in out and "torque_1" in out


def test_protocol_c_source(tmp_path, capsys):
    assert main(["protocol", "c-source", str(tmp_path / "c")]) == 0
    written = sorted(f.name for f in (tmp_path / "c").iterdir())
    assert written == ["uarm.c", "uarm.h", "uarm_framing.c", "uarm_framing.h"]
    assert main(["protocol", "c-source", str(tmp_path / "m"), "--name", "motor"]) == 0
    written = sorted(f.name for f in (tmp_path / "m").iterdir())
    assert written == ["motor.c", "motor.h", "motor_framing.c", "motor_framing.h"]  # issue 25 item 5
    framing = (tmp_path / "m" / "motor_framing.h").read_text()
    assert "MOTOR_FRAMING_H" in framing and "motor_uf_crc16" in framing and "UARM" not in framing
    assert main(["protocol", "c-source", str(tmp_path / "e"), "--no-framing"]) == 0
    assert sorted(f.name for f in (tmp_path / "e").iterdir()) == ["uarm.c", "uarm.h"]
    assert main(["protocol", "c-source", str(tmp_path / "d"), "--name", "not-an-identifier"]) == 2

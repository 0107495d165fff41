"""MCAP export round trip: the file read back with the `mcap` reader against samples and bus.log."""

from __future__ import annotations

import json
import math

import can
import numpy as np
import pytest
from mcap.reader import make_reader

from firmware_protocol.codec import decode
from rig.cli import main
from rig.experiment.runner import run_experiment
from rig.loading import load_config, with_faults
from rig.runlog import RunFolder, read_samples
from rig.runlog.record import Column, RecordWriter


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "run"
    cfg = with_faults(load_config(), ["drive_fault:node=joint2,after=0.1"])
    run_experiment(cfg, out=out, exact_out=True, duration=0.3)
    return out


def _read(path):
    """{topic: [(log_time, schema name, schema encoding, message)]} of an MCAP file, read by the stock reader
    (JSON messages as dicts, the foxglove.* protobuf ones decoded by mcap-protobuf-support)."""
    from mcap_protobuf.decoder import DecoderFactory

    out: dict[str, list] = {}
    factory, decoders = DecoderFactory(), {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "json":
                msg = json.loads(message.data)
            else:
                assert channel.message_encoding == "protobuf" and schema.name.startswith("foxglove.")
                if schema.id not in decoders:
                    decoders[schema.id] = factory.decoder_for("protobuf", schema)
                msg = decoders[schema.id](message.data)
            out.setdefault(channel.topic, []).append((message.log_time, schema.name, schema.encoding, msg))
    return out


def _none_as_nan(values):
    return np.array([math.nan if v is None else v for v in values], dtype=float)


def _joints(msg, field):
    return [getattr(j, field) if j.HasField(field) else math.nan for j in msg.joints]


def test_samples_round_trip_exactly(run, tmp_path):
    path = tmp_path / "run.mcap"
    assert main(["export", str(run), "--mcap", str(path)]) == 0
    got = _read(path)
    cols = read_samples(run / RunFolder.SAMPLES)
    rows = len(cols["t"])
    joints = got["/joint_states"]
    assert len(joints) == rows == 99  # cycles 0..98 ran; the FAULT frame tripped the check at cycle 99
    assert {(s, e) for _, s, e, _ in joints} == {("foxglove.JointStates", "protobuf")}
    for k in (0, 50, rows - 1):  # protobuf doubles and JSON's shortest repr both carry a float64 exactly
        ns, _, _, msg = joints[k]
        assert ns == round(cols["t"][k] * 1e9) == msg.timestamp.seconds * 10**9 + msg.timestamp.nanos
        assert [j.name for j in msg.joints] == ["joint1", "joint2", "joint3"]
        np.testing.assert_array_equal(_joints(msg, "position"), [cols[f"q{i}"][k] for i in (1, 2, 3)])
        np.testing.assert_array_equal(_joints(msg, "velocity"), [cols[f"dq{i}"][k] for i in (1, 2, 3)])
        np.testing.assert_array_equal(_joints(msg, "effort"), [cols[f"tau{i}"][k] for i in (1, 2, 3)])
        ref = got["/joint_states/reference"][k][3]
        np.testing.assert_array_equal(_joints(ref, "position"), [cols[f"qd{i}"][k] for i in (1, 2, 3)])
        true = got["/joint_states/true"][k][3]  # a simulated run: the plant's own state
        np.testing.assert_array_equal(_joints(true, "position"), [cols[f"q_true{i}"][k] for i in (1, 2, 3)])
        w = got["/wrench"][k][3]
        assert (w["cycle"], w["t"]) == (k, cols["t"][k])
        assert (w["force"]["x"], w["torque"]["z"]) == (cols["Fx"][k], cols["Mz"][k])
        tq = got["/torque"][k][3]
        np.testing.assert_array_equal(tq["disturbance"], [cols[f"tau_d{i}"][k] for i in (1, 2, 3)])
    np.testing.assert_array_equal(_none_as_nan([m["compute_us"] for *_, m in got["/loop"]]),
                                  cols["compute_us"])
    if "phase" in cols:  # the approach's rows are marked in the MCAP too (0 the experiment)
        np.testing.assert_array_equal([m["phase"] for *_, m in got["/loop"]], cols["phase"])
    lam_true = [m["true"][0] for *_, m in got["/constraint_force"]]
    if "lambda_true1" in cols:
        np.testing.assert_array_equal(_none_as_nan(lam_true), cols["lambda_true1"])
    else:  # a record without the column: null, never an invented number
        assert lam_true == [None] * rows


def test_a_four_second_run_spans_four_seconds_of_log_time(tmp_path):
    """The issue's check: one foxglove.JointStates a cycle, log times the run's t (lockstep too)."""
    out = tmp_path / "full"
    result = run_experiment(load_config(), out=out, exact_out=True)  # the paper's 4 s trajectory
    path = tmp_path / "full.mcap"
    assert main(["export", str(out), "--mcap", str(path)]) == 0
    got = _read(path)
    stamps = [ns for ns, *_ in got["/joint_states"]]
    assert len(stamps) == result.cycles == 4001  # cycles 0..4000 at 1 kHz
    assert stamps[0] == 0 and stamps[-1] == 4_000_000_000  # t of cycle k is k ms, to the ns
    assert all(b - a == 1_000_000 for a, b in zip(stamps, stamps[1:], strict=False))
    with open(path, "rb") as f:
        reader = make_reader(f)
        (att,) = list(reader.iter_attachments())
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert att.name == "robot.urdf" and att.data.decode() == (out / "robot.urdf").read_text()
    (ns, schema, _, desc), = got["/robot_description"]
    assert (ns, schema, desc["data"]) == (0, "std_msgs/String", att.data.decode())
    assert meta["run"]["backend"] == "sim" and meta["run"]["created"]


def test_can_frames_round_trip_against_bus_log(run, tmp_path):
    path = tmp_path / "run.mcap"
    main(["export", str(run), "--mcap", str(path)])
    frames = _read(path)["/can/frames"]
    # bus.log is in the order the tap saw frames, not strictly in time; the MCAP is in log-time order
    trace = sorted(can.LogReader(run / RunFolder.TRACE), key=lambda m: round(m.timestamp * 1e9))
    assert len(frames) == len(trace)
    bus_ns = lambda m: m["bus_time"]["sec"] * 10**9 + m["bus_time"]["nsec"]  # noqa: E731
    by_bus = sorted(frames, key=lambda f: bus_ns(f[3]))
    for (_, name, _, msg), ref in zip(by_bus, trace, strict=True):
        assert name == "uarm.CanFrame"
        assert abs(bus_ns(msg) - ref.timestamp * 1e9) <= 1000  # bus.log keeps µs: within 1 µs of it
        assert (msg["id"], bytes(msg["data"])) == (ref.arbitration_id, bytes(ref.data))
        assert msg["is_rx"] == ref.is_rx
    fault = [m for *_, m in frames if m["message"] == "FAULT"]
    assert fault and fault[0]["node"] == 2 and fault[0]["signals"]["fault_code"] == "overcurrent"
    assert decode(fault[0]["id"], bytes(fault[0]["data"])).fault_code.name == "OVERCURRENT"


def test_frames_are_on_the_runs_time_at_their_cycles_sync_and_the_trip_is_a_fatal_log(run, tmp_path):
    path = tmp_path / "run.mcap"
    main(["export", str(run), "--mcap", str(path)])
    got = _read(path)
    syncs = [ns for ns, _, _, m in got["/can/frames"] if m["message"] == "SYNC" and not m["is_rx"]]
    stamps = [ns for ns, *_ in got["/joint_states"]]
    assert syncs[:len(stamps)] == stamps  # SYNC k at cycle k's t
    times = [ns for ns, *_ in got["/can/frames"]]
    assert times == sorted(times) and times[-1] - stamps[-1] < 10_000_000  # nothing 10 ms past the stop
    (ns, schema, _, log), = got["/supervisor/events"]
    assert schema == "foxglove.Log" and log.level == 5  # FATAL
    assert log.message.startswith("FAULT frame: joint2 (node 2) fault OVERCURRENT")
    assert ns == stamps[-1]


def test_a_binary_record_is_read_in_preference_to_the_csv(run, tmp_path):
    """Beside a samples.csv, the export takes samples.bin: here the two differ in drive_fault2."""
    folder = tmp_path / "bin"
    folder.mkdir()
    for name in (RunFolder.META, RunFolder.STOP, RunFolder.TRACE, RunFolder.SAMPLES):
        (folder / name).write_bytes((run / name).read_bytes())
    cols = read_samples(run / RunFolder.SAMPLES)
    rows = len(cols["t"])
    for i in (1, 2, 3):
        cols.setdefault(f"drive_fault{i}", np.zeros(rows))  # a runner from before the drive flags
    cols["drive_fault2"] = (np.arange(rows) >= 90).astype(float)
    with RecordWriter(folder / "samples.bin", [Column(n, "") for n in cols]) as w:
        for k in range(rows):
            w.append([cols[n][k] for n in cols])
    path = tmp_path / "bin.mcap"
    assert main(["export", str(folder), "--mcap", str(path)]) == 0
    drives = _read(path)["/drives"]
    assert [m["fault"] for *_, m in drives][89:91] == [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


def test_export_of_a_folder_that_is_not_a_run_is_one_line(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--mcap", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("rig export: error:") and "not a run folder" in err and "\n" not in err


def test_the_arm_is_placed_for_the_3d_panel_by_its_kinematics(run, tmp_path):
    """/tf (foxglove.FrameTransforms) puts the sensor where the planar arm's forward kinematics put the tip,
    and /scene draws the rule and the measured force at the sensor."""
    path = tmp_path / "run.mcap"
    main(["export", str(run), "--mcap", str(path)])
    got = _read(path)
    cols = read_samples(run / RunFolder.SAMPLES)
    k = 60
    ns, schema, _, msg = got["/tf"][k]
    assert schema == "foxglove.FrameTransforms" and ns == got["/joint_states"][k][0]
    chain = {tf.child_frame_id: tf for tf in msg.transforms}
    assert {tf.parent_frame_id for tf in msg.transforms} == {"base", "link1", "link2", "link3"}
    x = y = heading = 0.0
    frame = "base"
    for child in ("link1", "link2", "link3", "sensor"):  # compose base -> ... -> sensor in the plane
        tf = chain[child]
        assert tf.parent_frame_id == frame
        dx = tf.translation.x
        x, y = x + dx * math.cos(heading), y + dx * math.sin(heading)
        heading += 2 * math.atan2(tf.rotation.z, tf.rotation.w)
        frame = child
    lengths = [link.length for link in load_config().arm.links]
    q = [cols[f"q{i}"][k] for i in (1, 2, 3)]
    fx = sum(lengths[i] * math.cos(sum(q[: i + 1])) for i in range(3))
    fy = sum(lengths[i] * math.sin(sum(q[: i + 1])) for i in range(3))
    assert math.hypot(x - fx, y - fy) < 1e-12  # float rounding of a few products and sums
    _, schema, _, update = got["/scene"][k]
    entities = {e.id: e for e in update.entities}
    assert schema == "foxglove.SceneUpdate" and {"rule", "force", "moment", "force_true"} <= set(entities)
    assert entities["rule"].frame_id == "rule" and entities["force"].frame_id == "sensor"
    (force,) = entities["force"].arrows
    magnitude = math.hypot(cols["Fx"][k], cols["Fy"][k], cols["Fz"][k])
    from rig.export.scene import FORCE_SCALE

    # the arrow's length is |F| times the scale (float rounding only)
    assert abs(force.shaft_length + force.head_length - magnitude * FORCE_SCALE) < 1e-12

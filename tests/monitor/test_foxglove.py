"""The live Foxglove server, heard by a real WebSocket client on loopback that subscribes and decodes
(JSON topics as JSON, the foxglove.* ones with the protobuf schema the server advertises)."""

from __future__ import annotations

import base64
import json
import socket
import struct
import time

import can
import pytest
from websockets.sync.client import connect

from rig.errors import RigError
from rig.experiment.row import columns
from rig.export.scene import ArmGeometry
from rig.export.urdf import urdf_xml
from rig.loading import load_config
from rig.monitor.foxglove import FoxglovePublisher, parse_address

TIMEOUT_S = 10.0  # bound on any wait for the server's threads
COLUMNS = [c.name for c in columns(3)]


def _row(k: int) -> list[float]:
    row = [float(k) / 1000.0] * len(COLUMNS)
    row[COLUMNS.index("cycle")] = float(k)
    row[COLUMNS.index("q2")] = 0.25
    row[COLUMNS.index("Fx")] = float("nan")  # JSON has no NaN: it must arrive as null
    return row


class Client:
    """A Foxglove WebSocket protocol client: advertise in, subscribe out, binary messages in."""

    def __init__(self, port: int) -> None:
        self._conn = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                             open_timeout=TIMEOUT_S)
        self.ws = self._conn.__enter__()  # entered here, left in close()
        self.channels: dict[str, dict] = {}
        self.subs: dict[int, str] = {}
        self._decoders: dict[str, object] = {}
        end = time.monotonic() + TIMEOUT_S
        while "/can/frames" not in self.channels and time.monotonic() < end:
            msg = json.loads(self.ws.recv(timeout=TIMEOUT_S))
            if msg.get("op") == "advertise":
                self.channels.update({c["topic"]: c for c in msg["channels"]})

    def subscribe(self, *topics: str) -> None:
        subs = []
        for n, topic in enumerate(topics, start=len(self.subs) + 1):
            self.subs[n] = topic
            subs.append({"id": n, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def message(self, timeout: float) -> tuple[str, int, dict] | None:
        try:
            data = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return None
        if isinstance(data, str):
            return None  # status or other JSON ops
        op, sub, ts = struct.unpack_from("<BIQ", data)
        assert op == 0x01  # MessageData
        topic = self.subs[sub]
        return topic, ts, self.decode(topic, data[13:])

    def decode(self, topic: str, payload: bytes):
        ch = self.channels[topic]
        if ch["encoding"] == "json":
            return json.loads(payload)
        assert ch["encoding"] == "protobuf" and ch["schemaEncoding"] == "protobuf"
        if topic not in self._decoders:
            from mcap.records import Schema
            from mcap_protobuf.decoder import DecoderFactory

            schema = Schema(id=1, name=ch["schemaName"], encoding="protobuf",
                            data=base64.b64decode(ch["schema"]))
            self._decoders[topic] = DecoderFactory().decoder_for("protobuf", schema)
        return self._decoders[topic](payload)

    def close(self) -> None:
        self._conn.__exit__(None, None, None)


@pytest.fixture
def publisher():
    cfg = load_config()
    pub = FoxglovePublisher("127.0.0.1", 0, COLUMNS, joint_names=["joint1", "joint2", "joint3"],
                            geometry=ArmGeometry.from_config(cfg), urdf=urdf_xml(cfg), simulated=True)
    yield pub
    pub.close()


def _pump(pub, client, want: set[str], frames: bool = False) -> dict[str, dict]:
    """Cycle the publisher (as the loop would) until a message of every wanted topic arrived."""
    got: dict[str, dict] = {}
    k = 0
    end = time.monotonic() + TIMEOUT_S
    while not want <= set(got) and time.monotonic() < end:
        pub.on_row(_row(k))
        if frames:
            pub.on_frame(can.Message(timestamp=1.5, arbitration_id=0x182, data=b"\x10\x00\x00\x1b"))
        k += 1
        m = client.message(0.0005 if k % pub.every else 0.005)
        if m:
            got.setdefault(m[0], (m[1], m[2]))
    return got


def test_a_subscriber_receives_the_joint_states_and_wrench(publisher):
    client = Client(publisher.port)
    try:
        assert client.channels["/joint_states"]["schemaName"] == "foxglove.JointStates"
        assert client.channels["/joint_states"]["encoding"] == "protobuf"
        assert json.loads(client.channels["/wrench"]["schema"])["title"] == "uarm.Wrench"
        client.subscribe("/joint_states", "/wrench", "/joint_states/true")
        got = _pump(publisher, client, {"/joint_states", "/wrench", "/joint_states/true"})
        (js_ns, js), (w_ns, w) = got["/joint_states"], got["/wrench"]
        assert [j.name for j in js.joints] == ["joint1", "joint2", "joint3"] and js.joints[1].position == 0.25
        # _row's t is cycle/1000: the log time is that t, the run's own time (here every column is t)
        t = js.joints[0].position
        assert js_ns == round(t * 1e9) == js.timestamp.seconds * 10**9 + js.timestamp.nanos
        assert w_ns == round(w["t"] * 1e9) and w["t"] == w["cycle"] / 1000.0
        assert w["force"]["x"] is None  # the NaN travelled as null
        assert set(got) <= {"/joint_states", "/wrench", "/joint_states/true"}  # nothing unsubscribed was sent
    finally:
        client.close()


def test_an_approach_before_t_0_is_served_from_its_first_row(publisher):
    """A run that first returns to the start has rows with t < 0; log times count from the first one."""
    client = Client(publisher.port)
    try:
        client.subscribe("/wrench")
        got, k, end = [], 0, time.monotonic() + TIMEOUT_S
        while len(got) < 3 and time.monotonic() < end:
            row = _row(k)
            row[COLUMNS.index("t")] = (k - 2000) / 1000.0  # 2 s of approach, then the experiment
            publisher.on_row(row)
            k += 1
            m = client.message(0.0005 if k % publisher.every else 0.005)
            if m:
                got.append(m)
        assert len(got) == 3, got
        for _, ns, w in got:  # the first row (t = -2 s) is log time 0
            assert ns == round((w["t"] + 2.0) * 1e9) and ns >= 0
    finally:
        client.close()


def test_the_urdf_goes_to_a_subscriber_of_robot_description(publisher):
    client = Client(publisher.port)
    try:
        assert client.channels["/robot_description"]["schemaName"] == "std_msgs/String"
        client.subscribe("/robot_description", "/tf", "/scene")
        got = _pump(publisher, client, {"/robot_description", "/tf", "/scene"})
        assert got["/robot_description"][1]["data"] == urdf_xml(load_config())
        frames = {tf.child_frame_id for tf in got["/tf"][1].transforms}
        assert frames == {"link1", "link2", "link3", "sensor", "rule"}  # every link of the URDF but base
        assert {e.id for e in got["/scene"][1].entities} >= {"rule", "force", "moment"}
    finally:
        client.close()


def test_can_frames_flow_only_to_a_subscriber(publisher):
    for k in range(3 * publisher.every):  # nobody listens: frames are not even queued
        publisher.on_row(_row(k))
        publisher.on_frame(can.Message(timestamp=1.0, arbitration_id=0x181, data=b"\x00\x00\x00\x00"))
    assert publisher.sent == 0 and len(publisher._frames) == 0
    client = Client(publisher.port)
    try:
        client.subscribe("/can/frames")
        got = _pump(publisher, client, {"/can/frames"}, frames=True)
        ns, frame = got["/can/frames"]
        assert (frame["id"], frame["data"], frame["bus_time"]) == (0x182, [0x10, 0, 0, 0x1B],
                                                                     {"sec": 1, "nsec": 500_000_000})
        assert ns == frame["timestamp"]["sec"] * 10**9 + frame["timestamp"]["nsec"] < 10**9  # the run's t
    finally:
        client.close()


def _bad_client(port: int) -> None:
    """A connection that is not a Foxglove client: plain HTTP, no WebSocket upgrade; the server drops it."""
    with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT_S) as s:
        s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        s.recv(1024)  # the server's refusal (or its close)


def test_failed_handshakes_are_counted_not_printed(publisher, capfd):
    for _ in range(3):
        _bad_client(publisher.port)
    end = time.monotonic() + TIMEOUT_S
    while publisher.failed_handshakes < 3 and time.monotonic() < end:
        time.sleep(0.01)  # the SDK logs from its own thread: wait for the count, bounded
    assert publisher.failed_handshakes == 3
    assert "handshake" not in capfd.readouterr().err


def test_the_address_defaults_to_loopback_8765_and_a_bad_port_is_one_line():
    assert parse_address(None) == ("127.0.0.1", 8765)
    assert parse_address(":9000") == ("127.0.0.1", 9000)
    assert parse_address("0.0.0.0:9001") == ("0.0.0.0", 9001)  # another interface only when named
    with pytest.raises(RigError, match=r"--foxglove 'x:y': the port 'y' is not a number"):
        parse_address("x:y")


def test_a_taken_port_is_a_clear_error(publisher):
    with pytest.raises(RigError, match=rf"cannot start the Foxglove server on 127.0.0.1:{publisher.port}"):
        FoxglovePublisher("127.0.0.1", publisher.port, COLUMNS)


def test_rig_run_foxglove_serves_the_run_paced_and_says_the_stop_and_the_bad_clients_once(tmp_path):
    import subprocess
    import sys

    # The client connects as soon as the port is printed, before the loop starts; the paced run then lasts
    # `duration` of wall time whatever the machine's speed: seconds of margin over the client's milliseconds.
    duration = 2.0
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-c", code, "run", "--duration", str(duration), "--out",
                             str(tmp_path), "--foxglove", "127.0.0.1:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline().strip()
        assert line.startswith("foxglove: ws://127.0.0.1:"), line
        port = int(line.rsplit(":", 1)[1])
        _bad_client(port)
        _bad_client(port)
        client = Client(port)
        try:
            client.subscribe("/joint_states", "/supervisor/events")
            got: dict[str, tuple] = {}
            end = time.monotonic() + TIMEOUT_S + 10 * duration
            while "/supervisor/events" not in got and time.monotonic() < end:
                m = client.message(0.1)
                if m:
                    got.setdefault(m[0], (m[1], m[2]))
            ns, js = got["/joint_states"]
            assert len(js.joints) == 3 and 0 <= ns <= duration * 1e9  # log time: the run's t
            log_ns, log = got["/supervisor/events"]  # the stop, sent before the server closed
            assert log.level == 2 and log.message.startswith("completed") and log_ns == round(duration * 1e9)
        finally:
            client.close()
        assert proc.wait(timeout=120) == 0
        # paced to the wall clock: the run cannot end sooner than its duration, on any machine
        assert time.monotonic() - start >= duration
        err = proc.stderr.read()
        assert "handshake failed" not in err
        assert err.count("foxglove: 2 connection(s) dropped: not a Foxglove WebSocket client") == 1, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)

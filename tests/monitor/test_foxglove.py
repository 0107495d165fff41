"""The live Foxglove server, heard by a real WebSocket client on loopback that subscribes and decodes."""

from __future__ import annotations

import json
import struct
import time

import can
import pytest
from websockets.sync.client import connect

from rig.errors import RigError
from rig.experiment.row import columns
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
        return self.subs[sub], ts, json.loads(data[13:])

    def close(self) -> None:
        self._conn.__exit__(None, None, None)


@pytest.fixture
def publisher():
    pub = FoxglovePublisher("127.0.0.1", 0, COLUMNS, joint_names=["joint1", "joint2", "joint3"])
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
            got.setdefault(m[0], m[2])
    return got


def test_a_subscriber_receives_the_joint_states_and_wrench(publisher):
    client = Client(publisher.port)
    try:
        assert client.channels["/joint_states"]["schemaName"] == "uarm.JointState"
        assert client.channels["/joint_states"]["encoding"] == "json"
        assert json.loads(client.channels["/wrench"]["schema"])["title"] == "uarm.Wrench"
        client.subscribe("/joint_states", "/wrench")
        got = _pump(publisher, client, {"/joint_states", "/wrench"})
        js, w = got["/joint_states"], got["/wrench"]
        assert js["name"] == ["joint1", "joint2", "joint3"] and js["position"][1] == 0.25
        assert js["t"] == js["cycle"] / 1000.0  # _row's t is cycle/1000: the message is that row's
        assert w["force"]["x"] is None  # the NaN travelled as null
        assert set(got) <= {"/joint_states", "/wrench"}  # nothing unsubscribed was sent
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
        frame = got["/can/frames"]
        assert (frame["id"], frame["data"], frame["timestamp"]) == (0x182, [0x10, 0, 0, 0x1B],
                                                                      {"sec": 1, "nsec": 500_000_000})
    finally:
        client.close()


def test_the_address_defaults_to_loopback_8765_and_a_bad_port_is_one_line():
    assert parse_address(None) == ("127.0.0.1", 8765)
    assert parse_address(":9000") == ("127.0.0.1", 9000)
    assert parse_address("0.0.0.0:9001") == ("0.0.0.0", 9001)  # another interface only when named
    with pytest.raises(RigError, match=r"--foxglove 'x:y': the port 'y' is not a number"):
        parse_address("x:y")


def test_a_taken_port_is_a_clear_error(publisher):
    with pytest.raises(RigError, match=rf"cannot start the Foxglove server on 127.0.0.1:{publisher.port}"):
        FoxglovePublisher("127.0.0.1", publisher.port, COLUMNS)


def test_rig_run_foxglove_serves_the_run_while_it_goes(tmp_path):
    import inspect
    import subprocess
    import sys

    from rig.experiment.runner import run_experiment

    if "publishers" not in inspect.signature(run_experiment).parameters:
        pytest.skip("run_experiment has no publishers= keyword yet (the lead adds it): the CLI path waits")
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, "run", "--duration", "3", "--out", str(tmp_path),
                             "--foxglove", "127.0.0.1:0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stderr.readline().strip()
        assert line.startswith("foxglove: ws://127.0.0.1:"), line
        client = Client(int(line.rsplit(":", 1)[1]))
        try:
            client.subscribe("/joint_states")
            end = time.monotonic() + TIMEOUT_S
            got = None
            while got is None and time.monotonic() < end:
                got = client.message(0.1)
            assert got is not None and got[0] == "/joint_states" and len(got[2]["position"]) == 3
        finally:
            client.close()
        assert proc.wait(timeout=120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)

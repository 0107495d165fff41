"""rig doctor's bus checks: the in-process simulated rig, a silent node, frames off the catalogue, and
`rig doctor` against `rig sim-serve` in a process of its own."""

import copy
import json
import subprocess
import sys
import uuid

import can
import pytest

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import NodeState, encode, messages
from rig.doctor import bus_checks
from rig.doctor.bus import check_bus
from rig.doctor.checks import Verdict
from rig.loading import config_from_dict
from rig.transport import open_transport
from sim_backend.attach.inproc import inproc_sim

CODE = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
BUS_CHECKS = ("bus", "heartbeats", "SYNC answered", "catalogue")


def by_name(checks):
    return {c.name: c for c in checks}


def config(raw, **changes):
    data = copy.deepcopy(raw)
    data["timing"]["configure_timeout_s"] = 0.3  # the bound a silent node is waited for: short here
    for path, value in changes.items():
        *keys, last = path.split(".")
        node = data
        for key in keys:
            node = node[int(key)] if key.isdigit() else node[key]
        node[last] = value
    return config_from_dict(data, "test.yaml")


def test_the_simulated_rig_passes_every_bus_check(raw):
    checks = by_name(bus_checks(config(raw), "sim"))
    assert [checks[n].verdict for n in BUS_CHECKS] == [Verdict.OK] * 4, checks
    assert "all 4 nodes" in checks["heartbeats"].found
    assert "all 5 state frames" in checks["SYNC answered"].found


def test_a_silent_node_is_named(raw):
    cfg = config(raw)
    with inproc_sim(cfg, seed=1) as sim:
        # the host expects the DAQ at node id 20; the simulated rig's DAQ is elsewhere and stays silent there
        host = sim.host_config(config(raw, **{"sensor.node_id": 20}))
        with open_transport(host) as transport:
            checks = by_name(check_bus(transport, host))
    beat = checks["heartbeats"]
    assert beat.verdict == Verdict.FAIL and "daq (node 20)" in beat.found and "joint" not in beat.found
    assert "SYNC answered" not in checks  # nothing sent to a bus whose nodes are not all there


def test_frames_off_the_catalogue_fail_it(raw):
    channel = f"doctor-{uuid.uuid4().hex}"
    cfg = config(raw, **{"bus.can.interface": "virtual", "bus.can.channel": channel})
    with open_transport(cfg) as transport, can.Bus(interface="virtual", channel=channel) as nodes:
        ids = [j.node_id for j in cfg.joints] + [cfg.sensor.node_id]
        for node in ids:  # every node heartbeats: the firmware is there
            fid, data = encode(messages.HEARTBEAT(node, NodeState.READY, 0, 1))
            nodes.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        enc = CATALOGUE.frame_id("ENC_STATE", ids[0])  # 4 bytes in the catalogue; this firmware sends 5
        nodes.send(can.Message(arbitration_id=enc, data=bytes(5), is_extended_id=False))
        checks = by_name(check_bus(transport, cfg))
    assert checks["heartbeats"].verdict == Verdict.OK
    cat = checks["catalogue"]
    assert cat.verdict == Verdict.FAIL and "c-source" in cat.fix
    assert f"0x{enc:03X} (ENC_STATE node {ids[0]}) 5 bytes, the catalogue's 4" in cat.found
    assert checks["SYNC answered"].verdict == Verdict.FAIL  # nobody answered the SYNC here


def test_a_virtual_bus_on_the_rig_backend_fails_at_once(raw):
    (check,) = bus_checks(config(raw), "rig")
    assert check.verdict == Verdict.FAIL and "virtual" in check.found and "--backend sim" in check.fix


@pytest.mark.parametrize("attach", [("socketcand",), ("serial", "--line", "tcp"), ("slcan",)])
def test_rig_doctor_against_sim_serve_in_another_process(attach, sim_serve, tmp_path):
    server = sim_serve("--attach", *attach)
    cfg = server.host_config(tmp_path)
    done = subprocess.run([sys.executable, "-c", CODE, "doctor", "--config", str(cfg), "--json", "--probe",
                           "0.02"], capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode in (0, 1), done.stderr  # 1: this host itself may not be ready (its kernel)
    report = json.loads(done.stdout)
    checks = {c["name"]: c for c in report["checks"]}
    assert [checks[n]["verdict"] for n in BUS_CHECKS] == ["ok"] * 4, checks
    assert report["ready"] == (done.returncode == 0) == all(c["verdict"] != "fail" for c in checks.values())

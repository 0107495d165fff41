"""The catalogue: the id plan of the brief, lengths that make the budget, and a DBC checked on load."""

from __future__ import annotations

import pytest

from firmware_protocol.catalogue import CATALOGUE, DAQ_MESSAGES, DBC_PATH, load_catalogue
from firmware_protocol.errors import CatalogueError, ProtocolError, UnknownFrameError, UnknownMessageError

# (base id, length, node-addressed, schedule): the design's id plan, lower id = higher priority.
PLAN = {
    "NMT": (0x000, 2, False, "event"),
    "ESTOP": (0x001, 1, True, "event"),
    "SYNC": (0x080, 1, False, "cycle"),
    "FAULT": (0x0A0, 4, True, "event"),
    "TORQUE_CMD": (0x100, 7, False, "cycle"),
    "ENC_STATE": (0x180, 4, True, "cycle"),
    "DAQ_A": (0x280, 7, True, "cycle"),
    "DAQ_B": (0x380, 7, True, "cycle"),
    "HEARTBEAT": (0x700, 3, True, "periodic"),
}


def test_every_message_of_the_plan_and_nothing_else():
    assert {s.name for s in CATALOGUE} == set(PLAN)
    for name, (base, length, addressed, schedule) in PLAN.items():
        spec = CATALOGUE.spec(name)
        got = (spec.base_id, spec.length, spec.node_addressed, spec.schedule)
        assert got == (base, length, addressed, schedule)


def test_priorities_follow_urgency():
    order = sorted(CATALOGUE, key=lambda s: s.base_id)
    assert [s.name for s in order][:3] == ["NMT", "ESTOP", "SYNC"]
    fid = CATALOGUE.frame_id
    assert fid("ESTOP", 31) < fid("SYNC") < fid("FAULT", 1)
    assert fid("FAULT", 31) < fid("TORQUE_CMD") < fid("ENC_STATE", 1)


@pytest.mark.parametrize("name,node,fid", [
    ("ENC_STATE", 2, 0x182), ("DAQ_A", 4, 0x284), ("DAQ_B", 4, 0x384), ("HEARTBEAT", 3, 0x703),
    ("ESTOP", 0, 0x001), ("FAULT", 1, 0x0A1), ("SYNC", 0, 0x080), ("TORQUE_CMD", 0, 0x100),
])
def test_frame_id_and_lookup_are_inverse(name, node, fid):
    assert CATALOGUE.frame_id(name, node) == fid
    spec, got_node = CATALOGUE.lookup(fid)
    assert (spec.name, got_node) == (name, node)


def test_every_valid_id_maps_back_to_one_message_and_node():
    ids = CATALOGUE.frame_ids()
    for fid, (spec, node) in ids.items():
        assert spec.frame_id(node) == fid
    # 1 + 32 + 1 + 31 + 1 + 31 * 4: every node-addressed message at every node, no collision
    assert len(ids) == 3 + 32 + 31 * 5


def test_field_widths_the_budget_depends_on():
    enc = CATALOGUE.spec("ENC_STATE")
    assert enc.signal("count").length == 24 and enc.signal("count").signed
    assert CATALOGUE.spec("SYNC").signal("counter").length == 4
    for name in ("TORQUE_CMD", "ENC_STATE", "DAQ_A", "DAQ_B"):
        assert CATALOGUE.spec(name).signal("counter").length == 4
    torque = CATALOGUE.spec("TORQUE_CMD").signal("torque_1")
    assert torque.scale == pytest.approx(1e-4) and torque.signed and torque.length == 16
    assert torque.maximum >= 2.0 and torque.minimum <= -2.0  # the +-2 N·m drives fit
    assert CATALOGUE.spec("TORQUE_CMD").joint_slots == 3


def test_the_count_is_absolute_over_the_joint_range_in_one_frame():
    # default rig: 4096 counts x 24 gear = 98304 counts a joint turn, joints within +-150 deg
    count = CATALOGUE.spec("ENC_STATE").signal("count")
    counts_per_turn = 4096 * 24
    assert count.raw_max / counts_per_turn > 80  # +-85 turns: no rollover in any real motion
    assert 150 / 360 * counts_per_turn > (1 << 15)  # why not 16 bits: +-150 deg would wrap


def test_enums_from_the_val_tables():
    nmt = CATALOGUE.enums["NmtCommand"]
    assert {m.name for m in nmt} == {"ENABLE", "DISABLE", "BRAKE_ON", "BRAKE_OFF", "RESET", "CLEAR_FAULT"}
    state = CATALOGUE.enums["NodeState"]
    assert [m.name for m in state] == ["BOOT", "READY", "OPERATIONAL", "FAULT", "STOPPED"]
    assert {"WATCHDOG", "OVERCURRENT", "ENCODER", "SATURATION", "ESTOP", "INTERNAL"} <= {
        m.name for m in CATALOGUE.enums["FaultCode"]}
    # one table shared by HEARTBEAT.state and FAULT.node_state
    state_enum = CATALOGUE.spec("HEARTBEAT").signal("state").enum
    assert state_enum == CATALOGUE.spec("FAULT").signal("node_state").enum == "NodeState"


def test_senders_say_who_sends_what():
    assert CATALOGUE.spec("ENC_STATE").senders == ("JOINT",)
    assert CATALOGUE.spec("DAQ_A").senders == ("DAQ",)
    assert set(CATALOGUE.spec("HEARTBEAT").senders) == {"JOINT", "DAQ"}
    assert CATALOGUE.spec("TORQUE_CMD").senders == ("HOST",)


def test_unknown_names_ids_and_nodes_are_protocol_errors():
    with pytest.raises(UnknownMessageError, match="ENC_STAT"):
        CATALOGUE.spec("ENC_STAT")
    with pytest.raises(UnknownFrameError, match="0x555"):
        CATALOGUE.lookup(0x555)
    with pytest.raises(UnknownFrameError, match="ENC_STATE.*node.*32"):
        CATALOGUE.frame_id("ENC_STATE", 32)
    with pytest.raises(UnknownFrameError, match="SYNC.*not node-addressed"):
        CATALOGUE.frame_id("SYNC", 1)
    with pytest.raises(UnknownFrameError, match="FAULT"):
        CATALOGUE.frame_id("FAULT", 0)  # 0x0A0 is no frame: FAULT comes from nodes 1..31


def test_loaded_once():
    assert load_catalogue() is CATALOGUE
    assert load_catalogue(DBC_PATH) is load_catalogue(DBC_PATH)


def _variant(tmp_path, old: str, new: str):
    text = DBC_PATH.read_text(encoding="utf-8")
    assert old in text
    p = tmp_path / "variant.dbc"
    p.write_text(text.replace(old, new), encoding="utf-8")
    return load_catalogue(p)


def test_a_colliding_id_plan_is_refused(tmp_path):
    # DAQ_A moved to 0x180 collides with ENC_STATE at every node
    with pytest.raises(CatalogueError, match="collides"):
        _variant(tmp_path, "BO_ 640 DAQ_A: 7 DAQ", "BO_ 400 DAQ_A: 7 DAQ")


def test_a_range_wider_than_its_bits_is_refused(tmp_path):
    with pytest.raises(CatalogueError, match="torque_1.*does not fit"):
        _variant(tmp_path, '(0.0001,0) [-3.2768|3.2767] "N.m" JOINT\n SG_ torque_2',
                 '(0.0001,0) [-5|5] "N.m" JOINT\n SG_ torque_2')


def test_a_malformed_or_missing_dbc_is_a_catalogue_error(tmp_path):
    with pytest.raises(CatalogueError, match="not a valid DBC"):
        _variant(tmp_path, "BO_ 256 TORQUE_CMD: 7 HOST", "BO_ 256 TORQUE_CMD 7 HOST")
    with pytest.raises(ProtocolError, match="cannot read"):
        load_catalogue(tmp_path / "missing.dbc")


def test_the_joint_slots_are_named_once_in_bit_order():
    torque = CATALOGUE.spec("TORQUE_CMD")
    assert [s.name for s in torque.slot_signals] == ["torque_1", "torque_2", "torque_3"]
    assert [s.start for s in torque.slot_signals] == [0, 16, 32]  # slot k is the k-th joint
    assert CATALOGUE.spec("ENC_STATE").slot_signals == ()  # not a per-joint message


def test_joint_slots_of_mixed_layouts_are_refused(tmp_path):
    # four slots would take the counter as the fourth joint's torque
    with pytest.raises(CatalogueError, match="TORQUE_CMD: UarmJointSlots 4.*counter"):
        _variant(tmp_path, 'BA_ "UarmJointSlots" BO_ 256 3;', 'BA_ "UarmJointSlots" BO_ 256 4;')


def test_the_frames_each_node_sends_every_sync_come_from_the_dbc():
    assert DAQ_MESSAGES == CATALOGUE.cycle_messages("DAQ") == ("DAQ_A", "DAQ_B")  # the DAQ's sample
    assert CATALOGUE.cycle_messages("JOINT") == ("ENC_STATE",)  # not FAULT (an event) nor HEARTBEAT
    assert CATALOGUE.cycle_messages("HOST") == ("SYNC", "TORQUE_CMD")
    assert CATALOGUE.cycle_messages("NOBODY") == ()


def test_the_daq_channels_split_over_two_frames():
    daq = DAQ_MESSAGES
    assert CATALOGUE.numbered(daq, "ch") == (("ch_1", "ch_2", "ch_3"), ("ch_4", "ch_5", "ch_6"))
    assert CATALOGUE.numbered(daq, "sat") == (("sat_1", "sat_2", "sat_3"), ("sat_4", "sat_5", "sat_6"))
    with pytest.raises(CatalogueError, match="DAQ_B/DAQ_A: ch_k signals must run"):
        CATALOGUE.numbered(("DAQ_B", "DAQ_A"), "ch")  # channel 4 is not channel 1

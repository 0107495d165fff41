"""The per-node catalogue: what a deep copy of every message would give, and the catalogue left as it was."""

import copy

import cantools

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.expand import expanded_database, expanded_dbc

NODES = {"HOST": [0], "JOINT": [1, 2, 3], "DAQ": [10]}


def _deep_copied(nodes):
    """The expansion with every message deep-copied: the reference the shallow copies must equal."""
    source, messages = CATALOGUE.database, []
    for spec in CATALOGUE:
        original = source.get_message_by_name(spec.name)
        if not spec.node_addressed:
            messages.append(copy.deepcopy(original))
            continue
        for node in sorted({n for kind in spec.senders for n in nodes.get(kind, ())
                            if spec.node_min <= n <= spec.node_max}):
            msg = copy.deepcopy(original)
            msg.frame_id, msg.name = spec.frame_id(node), f"{spec.name}_{node}"
            messages.append(msg)
    return cantools.database.can.Database(messages=messages, nodes=source.nodes, buses=source.buses,
                                          dbc_specifics=source.dbc)


def test_the_expanded_text_is_the_deep_copies_and_leaves_the_catalogue_alone():
    before = CATALOGUE.database.as_dbc_string()
    db = expanded_database(NODES)
    assert db.as_dbc_string() == _deep_copied(NODES).as_dbc_string()
    assert CATALOGUE.database.as_dbc_string() == before
    assert expanded_dbc(NODES) == db.as_dbc_string()
    # and the expanded catalogue decodes a node's frame by its own id, as cantools decode does with bus.log
    joint2 = next(m for m in db.messages if m.name.endswith("_2") and m.signals)
    sample = {s.name: s.minimum if s.minimum is not None else 0 for s in joint2.signals}
    data = joint2.encode(sample, strict=False)
    assert db.decode_message(joint2.frame_id, data).keys() == sample.keys()

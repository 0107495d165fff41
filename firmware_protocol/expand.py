"""A per-node copy of the catalogue, for tools that know nothing of node ids in frame ids.

`cantools decode` and `cantools monitor` look frames up by their exact id; the catalogue defines each
node-addressed message once at base id + 0. For a given topology this writes one message per (message,
node), named e.g. ENC_STATE_2, so a run's bus trace decodes with stock tools.
"""

from __future__ import annotations

import copy
import functools
import hashlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from . import speccache
from .catalogue import CATALOGUE, Catalogue

if TYPE_CHECKING:
    import cantools


def expanded_database(nodes: Mapping[str, Sequence[int]], catalogue: Catalogue = CATALOGUE
                      ) -> cantools.database.can.Database:
    """`nodes` maps a sender kind of the catalogue ("JOINT", "DAQ", "HOST") to the node ids it has."""
    import cantools

    source = catalogue.database
    messages = []
    for spec in catalogue:
        original = source.get_message_by_name(spec.name)
        if not spec.node_addressed:
            messages.append(copy.copy(original))
            continue
        ids = sorted({n for kind in spec.senders for n in nodes.get(kind, ())
                      if spec.node_min <= n <= spec.node_max})
        for node in ids:
            # A shallow copy: the copies share the original's signals, which nothing here changes; the
            # Database refreshes each copy's own codec tables. (A deep copy is much slower.)
            msg = copy.copy(original)
            msg.frame_id = spec.frame_id(node)
            msg.name = f"{spec.name}_{node}"
            messages.append(msg)
    return cantools.database.can.Database(messages=messages, nodes=source.nodes, buses=source.buses,
                                          dbc_specifics=source.dbc)


def expanded_dbc(nodes: Mapping[str, Sequence[int]], catalogue: Catalogue = CATALOGUE) -> str:
    """The expanded catalogue as DBC text; made once per topology in a process (a sweep runs the same
    topology thousands of times, and an expansion is slow next to a run) and kept in the on-disk cache
    (firmware_protocol.speccache) for the next process, keyed by the catalogue, this code and the topology."""
    key = tuple(sorted((kind, tuple(ids)) for kind, ids in nodes.items()))
    return _expanded_dbc(key, catalogue)


@functools.lru_cache(maxsize=16)
def _expanded_dbc(key: tuple[tuple[str, tuple[int, ...]], ...], catalogue: Catalogue) -> str:
    digest = None
    if catalogue.key:
        source = Path(__file__).read_bytes()
        digest = hashlib.sha256(f"{catalogue.key}:{key!r}:".encode() + source).hexdigest()
        text = speccache.load("expanded", digest)
        if isinstance(text, str):
            return text
    text = expanded_database(dict(key), catalogue).as_dbc_string()
    if digest is not None:
        speccache.store("expanded", digest, text)
    return text

"""C pack/unpack code for the firmware, from the same DBC, by cantools' own C generator.

Frame ids in the C header are the node-agnostic base ids (node 0): a node's firmware adds its node
id to the base of every node-addressed message, as the host does (see catalogue.py).
"""

from __future__ import annotations

from pathlib import Path

from cantools.database.can.c_source import generate

from .catalogue import CATALOGUE, Catalogue
from .errors import ProtocolError


def write_c_source(
    outdir: str | Path, name: str = "uarm", node: str | None = None, catalogue: Catalogue = CATALOGUE
) -> tuple[Path, Path]:
    """Write `<name>.h` and `<name>.c` into `outdir`; with `node` (HOST, JOINT, DAQ), packers only for
    what that node sends and unpackers for the rest. Returns the two paths."""
    if not name.isidentifier():
        raise ProtocolError(f"C source: name {name!r} must be a C identifier (it prefixes every symbol)")
    nodes = [n.name for n in catalogue.database.nodes]
    if node is not None and node not in nodes:
        raise ProtocolError(f"C source: node {node!r} is not one of the catalogue's nodes {nodes}")
    out = Path(outdir)
    header_name, source_name = f"{name}.h", f"{name}.c"
    header, source, _fuzzer, _makefile = generate(
        catalogue.database, name, header_name, source_name, f"{name}_fuzzer.c",
        floating_point_numbers=True, node_name=node, use_round=True,
    )
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / header_name).write_text(header, encoding="utf-8")
        (out / source_name).write_text(source, encoding="utf-8")
    except OSError as exc:
        raise ProtocolError(f"C source: cannot write into {out}: {exc.strerror}") from None
    return out / header_name, out / source_name

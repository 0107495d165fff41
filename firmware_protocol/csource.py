"""C for the firmware: pack/unpack code from the same DBC, by cantools' own C generator, and the serial
framing (csrc/framing.c, the C twin of framing.py) for a node that talks to the host over a UART.

Frame ids in the C header are the node-agnostic base ids (node 0): a node's firmware adds its node
id to the base of every node-addressed message, as the host does (see catalogue.py).
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

from cantools.database.can.c_source import generate

from .catalogue import CATALOGUE, Catalogue
from .errors import ProtocolError

# The first lines of both files: they are output, and say where from (the committed sim_backend/csrc copy)
GENERATED = (
    "/* GENERATED: do not edit. Written by `rig protocol c-source` (firmware_protocol.csource, with\n"
    " * cantools' C generator) from the message catalogue uarm.dbc: change the DBC and regenerate. */\n"
)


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
        (out / header_name).write_text(GENERATED + header, encoding="utf-8")
        (out / source_name).write_text(GENERATED + source, encoding="utf-8")
    except OSError as exc:
        raise ProtocolError(f"C source: cannot write into {out}: {exc.strerror}") from None
    return out / header_name, out / source_name


FRAMING_FILES = ("framing.h", "framing.c")  # as the package ships them (csrc/), symbols prefixed uf_


def framing_names(name: str = "uarm") -> tuple[str, str]:
    """The framing files `rig protocol c-source --name NAME` writes: NAME_framing.h and NAME_framing.c."""
    return f"{name}_framing.h", f"{name}_framing.c"


def _renamed(text: str, name: str) -> str:
    """The shipped framing C with NAME's prefix: its include guard, its #include, every uf_/UF_ symbol
    (NAME_uf_crc16, NAME_UF_OK), so two named framings link into one firmware without a clash."""
    header = framing_names(name)[0]
    text = text.replace("UARM_FRAMING_H", f"{name.upper()}_FRAMING_H")
    text = text.replace('#include "framing.h"', f'#include "{header}"')
    text = re.sub(r"\buf_", f"{name}_uf_", text)
    return re.sub(r"\bUF_", f"{name.upper()}_UF_", text)


def write_framing_source(outdir: str | Path, name: str = "uarm") -> tuple[Path, Path]:
    """Write NAME_framing.h and NAME_framing.c (COBS, CRC-16, frames, a streaming decoder; no allocation,
    plain C99) into `outdir`, the package's framing.h/.c with NAME's prefix. Returns the two paths."""
    if not name.isidentifier():
        raise ProtocolError(f"C source: name {name!r} must be a C identifier (it prefixes every symbol)")
    out = Path(outdir)
    written = []
    try:
        out.mkdir(parents=True, exist_ok=True)
        for shipped, target in zip(FRAMING_FILES, framing_names(name), strict=True):
            text = resources.files("firmware_protocol").joinpath("csrc", shipped).read_text(encoding="utf-8")
            (out / target).write_text(_renamed(text, name), encoding="utf-8")
            written.append(out / target)
    except FileNotFoundError as exc:
        raise ProtocolError(f"C source: {exc.filename} is not in this installation of firmware_protocol "
                            "(reinstall the package)") from None
    except OSError as exc:
        raise ProtocolError(f"C source: cannot write into {out}: {exc.strerror}") from None
    return written[0], written[1]

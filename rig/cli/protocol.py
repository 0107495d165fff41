"""rig protocol: tools around the firmware protocol (the frame table, C source for the firmware)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="protocol_command", metavar="TOOL", required=True)
    c = sub.add_parser("c-source", help="write pack/unpack C for the firmware (cantools' C generator) and "
                                        "the serial framing (<name>_framing.h, <name>_framing.c)")
    c.add_argument("outdir", help="folder for <name>.h, <name>.c, <name>_framing.h and <name>_framing.c")
    c.add_argument("--name", default="uarm",
                   help="prefix of every C symbol and file name, the framing's too (default uarm)")
    c.add_argument("--node", choices=("HOST", "JOINT", "DAQ"),
                   help="packers only for what this node sends, unpackers for the rest (default: both)")
    c.add_argument("--no-framing", action="store_true",
                   help="leave out the framing files (the UART framing; a CAN-only node needs none)")
    sub.add_parser("frames", help="print the message catalogue: ids, lengths, senders, schedule, signals")


def _frames() -> str:
    from firmware_protocol.catalogue import CATALOGUE

    lines = []
    for spec in CATALOGUE:
        ids = (f"0x{spec.base_id:03X}+node ({spec.node_min}..{spec.node_max})" if spec.node_addressed
               else f"0x{spec.base_id:03X}")
        senders = ",".join(spec.senders)
        lines.append(f"{spec.name:<11} {ids:<22} {spec.length} B  {senders:<15} {spec.schedule}")
        for s in spec.signals:
            scale = f" x{s.scale:g}" if s.kind == "float" else ""
            lines.append(f"    {s.name:<17} bits {s.start:>2}..{s.start + s.length - 1:<2} "
                         f"{'signed' if s.signed else 'unsigned':<8} {s.kind:<5}{scale} {s.unit}".rstrip())
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if args.protocol_command == "frames":
        print(_frames())
        return 0
    from firmware_protocol.csource import write_c_source, write_framing_source

    header, source = write_c_source(args.outdir, name=args.name, node=args.node)
    print(f"wrote {header} and {source}")
    if not args.no_framing:
        header, source = write_framing_source(args.outdir, name=args.name)
        print(f"wrote {header} and {source} (the serial framing: COBS, CRC-16/CCITT-FALSE, docs/protocol.md)")
    return 0

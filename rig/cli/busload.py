"""rig bus-load: the worst-case CAN bit budget of one control cycle, from the catalogue and the config.

Exits 2 when the worst case does not fit under the ceiling, so a config that cannot run is caught
before anything talks to the rig.
"""

from __future__ import annotations

import argparse
import sys

from . import args as types

DEFAULT_FD_DATA_BITRATE = 2_000_000  # bit/s: what ISO 11898-2:2016 transceivers are specified for


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--rate", type=types.positive_float, metavar="HZ",
                   help="control rate (default: timing.rate_hz)")
    p.add_argument("--bitrate", type=types.positive_float, metavar="BPS",
                   help="nominal bit rate (default: bus.can.bitrate)")
    p.add_argument("--ceiling", type=types.positive_float, metavar="FRAC",
                   help="worst-case load allowed, fraction (default: bus.load_ceiling)")
    p.add_argument("--joints", type=types.positive_int, metavar="N",
                   help="joint nodes (default: the config's joints)")
    p.add_argument("--fd", action="store_true", help="CAN FD with bit-rate switch (also if bus.can.fd)")
    p.add_argument("--data-bitrate", type=types.positive_float, metavar="BPS",
                   help="FD data-phase rate (default: bus.can.options.data_bitrate, else 2 Mbit/s)")


def format_budget(b, joints: int, daq_nodes: int, heartbeat_period_s: float) -> str:
    kind = (f"CAN FD, data phase at {b.fd_data_bitrate:,.0f} bit/s" if b.fd_data_bitrate
            else "classic CAN, 11-bit ids")
    lines = [
        f"One control cycle at {b.rate_hz:g} Hz on {b.bitrate:,.0f} bit/s ({kind}); "
        f"{joints} joint node(s), {daq_nodes} DAQ node(s)",
        f"{'frame':<12}{'bytes':>6}{'frames':>10}{'worst bits':>12}{'no-stuff':>10}{'worst/cycle':>13}",
    ]
    for f in b.frames:
        count = f"{f.count}" if f.schedule == "cycle" else f"{f.count}/{heartbeat_period_s:g}s"
        lines.append(f"{f.name:<12}{f.length:>6}{count:>10}{f.worst_bits:>12.1f}{f.nostuff_bits:>10.1f}"
                     f"{f.worst_total:>13.1f}")
    lines += [
        f"{'total':<12}{'':>38}{b.worst_bits:>13.1f}",
        f"budget {b.budget_bits:,.0f} bit times a cycle: worst case {100 * b.load:.1f} %, "
        f"no stuffing {100 * b.nostuff_load:.1f} %; ceiling {100 * b.ceiling:.0f} %",
        f"the worst case stays under the ceiling up to {b.max_rate_hz:,.0f} Hz",
        "event frames, not in the cycle (worst bits each): "
        + ", ".join(f"{e.name} {e.worst_bits:.0f}" for e in b.events),
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from firmware_protocol.busload import budget, schedule
    from rig.loading import load_config

    cfg = load_config(args.config)
    rate = args.rate if args.rate is not None else cfg.timing.rate_hz
    bitrate = args.bitrate if args.bitrate is not None else cfg.bus.can.bitrate
    ceiling = args.ceiling if args.ceiling is not None else cfg.bus.load_ceiling
    joints = args.joints if args.joints is not None else len(cfg.joints)
    fd_rate = None
    if args.fd or cfg.bus.can.fd:
        fd_rate = args.data_bitrate or cfg.bus.can.options.get("data_bitrate") or DEFAULT_FD_DATA_BITRATE
    daq_nodes = 1  # the config has one sensor, one DAQ node
    period = cfg.timing.heartbeat_period_s
    b = budget(schedule(joints, daq_nodes), rate, bitrate, ceiling, period, fd_data_bitrate=fd_rate)
    print(format_budget(b, joints, daq_nodes, period))
    if not b.fits:
        way_out = "a faster data phase" if fd_rate else "CAN FD (--fd)"
        print(f"rig bus-load: error: the worst case, {100 * b.load:.1f} % of the bit budget, is over the "
              f"ceiling of {100 * b.ceiling:.0f} % at {rate:g} Hz on {bitrate:,.0f} bit/s: lower the rate "
              f"(at most {b.max_rate_hz:,.0f} Hz), raise the bit rate or use {way_out}", file=sys.stderr)
        return 2
    return 0

"""rig doctor: is this host ready for the 1 kHz loop? One line a check (verdict, what was found, the fix)."""

from __future__ import annotations

import argparse
import sys

from . import args as types


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--backend", choices=("sim", "rig"), default="rig",
                   help="rig: check the configured bus and its nodes (default); sim: the in-process "
                        "simulated rig instead")
    p.add_argument("--realtime", type=types.realtime_priority, default=50, metavar="PRIO",
                   help="the SCHED_FIFO priority to check for and probe at (default 50)")
    p.add_argument("--probe", type=types.positive_float, default=2.0, metavar="S",
                   help="seconds of the timing probe at the configured rate (default 2; half of it at "
                        "SCHED_FIFO where permitted)")
    p.add_argument("--json", action="store_true", help="print the checks as one JSON object instead")
    p.epilog = "Exit 0 when no check failed (the host is ready), 1 when one did."


def run(args: argparse.Namespace) -> int:
    from rig.doctor import diagnose, ready
    from rig.loading import load_config

    cfg = load_config(args.config)
    checks = []
    for check in diagnose(cfg, args.backend, priority=args.realtime, probe_s=args.probe):
        checks.append(check)
        if not args.json:
            print(check.line(), flush=True)
    ok = ready(checks)
    if args.json:
        import json

        json.dump({"ready": ok, "checks": [c.as_dict() for c in checks]}, sys.stdout, indent=1)
        print()
    else:
        failed = [c.name for c in checks if c.verdict == "fail"]
        print("ready: this host can run the loop" if ok else f"not ready: {len(failed)} failed "
              f"({', '.join(failed)})")
    return 0 if ok else 1

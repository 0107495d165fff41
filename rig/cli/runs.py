"""rig runs prune: remove old run folders from a runs folder (a dry run unless --yes)."""

from __future__ import annotations

import argparse
import datetime as _dt

from . import args as types


def _age(text: str) -> float:
    from rig.runlog.prune import parse_age

    try:
        return parse_age(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    prune = sub.add_parser("prune", help="remove run folders by count or age (lists them unless --yes)",
                           description="Remove run folders by count or age. Without --yes it only lists "
                                       "what it would remove; only run folders (a meta.yaml or samples.bin "
                                       "inside) are ever removed, never a run still going.")
    prune.add_argument("--out", type=types.path, default="runs", help="the runs folder (default runs/)")
    prune.add_argument("--keep", type=types.positive_int, metavar="N", help="keep the newest N runs")
    prune.add_argument("--older-than", type=_age, metavar="AGE",
                       help="remove runs older than AGE: 30m, 12h, 7d, 2w (with --keep: both must hold)")
    prune.add_argument("--yes", action="store_true", help="remove them (default: a dry run)")


def run(args: argparse.Namespace) -> int:
    from rig.runlog.prune import remove, select

    chosen = select(args.out, keep=args.keep, older_than_s=args.older_than)
    total = sum(r.bytes for r in chosen)
    for r in chosen:
        if args.yes:
            remove(r)
        when = _dt.datetime.fromtimestamp(r.time).strftime("%Y-%m-%d %H:%M")
        print(f"{'removed' if args.yes else 'would remove'} {r.path}  ({when}, {r.bytes / 1e6:.1f} MB)")
    if args.yes:
        print(f"removed {len(chosen)} run folder(s), {total / 1e6:.1f} MB")
    else:
        print(f"{len(chosen)} run folder(s), {total / 1e6:.1f} MB would be removed; add --yes to remove them")
    return 0

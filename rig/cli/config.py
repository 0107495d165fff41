"""rig config show: the config a command would run, resolved (its chain of `base:` files merged, checked,
every default written out) and printed as YAML that `--config` takes back unchanged."""

from __future__ import annotations

import argparse

from . import args as types


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    show = sub.add_parser("show", help="print the resolved config (bases merged, every default written out)",
                          description="print the resolved config (bases merged, every default written out)")
    show.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")


def run(args: argparse.Namespace) -> int:
    import yaml

    from rig.loading import load_config, read_composed

    cfg = load_config(args.config)  # refused here, one line, if any file of the chain is wrong
    files = read_composed(args.config).files
    chain = f"{files[0]}" + "".join(f"\n#   on {f}" for f in files[1:])
    print(f"# rig config show: {chain}\n# resolved: bases merged, checked, every default written out")
    print(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, allow_unicode=True).rstrip())
    return 0

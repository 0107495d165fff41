"""rig tune: Optuna over a controller's gains, each trial scored over sampled plants, on Dask."""

from __future__ import annotations

import argparse
from pathlib import Path

from .sweep import add_cluster_arguments, check_cluster_arguments


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", help="tuning spec YAML (see docs/campaigns.md)")
    p.add_argument("--resume", metavar="DIR", help="finish the study in DIR (its spec.yaml is used)")
    add_cluster_arguments(p)


def run(args: argparse.Namespace) -> int:
    from rig.campaign.tune import load_tune_spec, new_folder, tune
    from rig.errors import RigError

    check_cluster_arguments(args)
    if bool(args.spec) == bool(args.resume):
        raise RigError("give a spec to start a study, or --resume DIR to finish one (not both)")
    if args.spec:
        spec = load_tune_spec(args.spec)
        folder = new_folder(Path(args.out), spec.name, spec.text)
    else:
        folder = Path(args.resume)
        if not (folder / "spec.yaml").is_file():
            raise RigError(f"{folder}: not a tuning folder (no spec.yaml in it)")
        spec = load_tune_spec(folder / "spec.yaml")
    print(f"{spec.source}: {spec.trials} trials x {len(spec.plants)} plants, {spec.sampler}, "
          f"{'objectives ' + ' and '.join(spec.objectives) if spec.multi else 'scalar objective'} "
          f"({spec.statistic} over the plants)")
    print(f"study folder: {folder}")
    out = tune(spec, folder, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress,
               resume=bool(args.resume))
    ind = out.chosen["indices"]
    print(f"chosen: trial {out.chosen['trial']}: "
          + ", ".join(f"{k} = {v:.6g}" for k, v in out.chosen["params"].items()))
    print("  reached " + ", ".join(f"{k} {v:.5g}" for k, v in ind.items()))
    if out.baseline is not None:
        print("  base gains " + ", ".join(f"{k} {v:.5g}" for k, v in out.baseline["indices"].items()))
    for path in out.files:
        print(f"wrote {path}")
    print(f"run it: rig run --config {folder / 'tuned.yaml'}")
    return 0

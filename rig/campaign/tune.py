"""Gain tuning with Optuna: the genetic search the paper leaves as future work (Section 8), on Dask.

Each trial proposes gains; the gains run on every plant of a fixed sample (the same plants for every trial,
so trials are compared on equal terms) and the trial's score is the mean, or a quantile, of the indices
over those plants: gains good for the rig as it may be, not for one model. Two objectives by default,
tracking error and control effort (the paper's two concerns), searched by NSGA-II; a weighted scalar
objective with TPE or CMA-ES is the alternative. The study lives in the campaign's SQLite file, so it
resumes and `optuna-dashboard sqlite:///DIR/campaign.sqlite` shows it. A trial any of whose runs a
safety check stopped fails: such gains are out, whatever their indices.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rig.experiment.table4 import CONTROLLERS
from rig.yamlfile import read_text

from . import executor, paths
from .spec import (
    DISTRIBUTIONS,
    SpecError,
    check_distribution,
    expand_vary,
    fail,
    finite_number,
    load_base,
    read_mapping,
)
from .store import DB_NAME, INDICES

SAMPLERS = ("nsga2", "tpe", "cmaes")
TOP_KEYS = {"name", "base", "controller", "duration", "trials", "sampler", "objective", "statistic",
            "population", "seed", "plants", "space", "stall_timeout_s"}


@dataclass
class Dimension:
    path: str
    kind: str  # uniform | loguniform | integers
    lo: float
    hi: float
    base_value: Any


@dataclass
class TuneSpec:
    name: str
    source: str
    text: str
    base: dict
    controller: str
    duration: float | None
    trials: int
    sampler: str
    objectives: list[str]  # two for multi-objective, else the keys of weights
    weights: dict[str, float] | None  # scalar objective: sum of weight * statistic
    statistic: str  # "mean" or "q0.9"
    population: int
    seed: int
    plants: list[dict[str, Any]]  # varied values of each sampled plant
    space: list[Dimension]
    stall_timeout_s: float

    @property
    def multi(self) -> bool:
        return self.weights is None


def load_tune_spec(path: str | Path) -> TuneSpec:
    p = Path(path)
    return tune_spec_from_text(read_text(p, "tuning spec", SpecError), str(p), p.resolve().parent)


def _int(source: str, where: str, v: Any, lo: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < lo:
        raise fail(source, where, f"expected a whole number >= {lo}, got {v!r}")
    return v


def tune_spec_from_text(text: str, source: str, spec_dir: Path) -> TuneSpec:
    data = read_mapping(text, source)
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise fail(source, unknown[0], f"unknown key (a tuning spec has {', '.join(sorted(TOP_KEYS))})")
    base = load_base(source, spec_dir, data.get("base"))
    controller = data.get("controller", "fs1")
    if controller not in CONTROLLERS:
        raise fail(source, "controller",
                    f"unknown controller {controller!r} (one of {', '.join(CONTROLLERS)})")
    sampler = data.get("sampler", "nsga2")
    if sampler not in SAMPLERS:
        raise fail(source, "sampler", f"unknown sampler {sampler!r} (one of {', '.join(SAMPLERS)})")
    objective = data.get("objective", ["L2_rad", "E_tau_Nms"])
    weights = None
    if isinstance(objective, list):
        if len(objective) != 2 or any(o not in INDICES for o in objective):
            raise fail(source, "objective", f"a multi-objective study takes two of {', '.join(INDICES)}")
        objectives = list(objective)
    elif isinstance(objective, dict) and objective:
        for k, w in objective.items():
            if k not in INDICES:
                raise fail(source, f"objective.{k}", f"unknown index (one of {', '.join(INDICES)})")
            if finite_number(source, f"objective.{k}", w) <= 0:
                raise fail(source, f"objective.{k}", f"a weight must be > 0, got {w}")
        weights = {k: float(w) for k, w in objective.items()}
        objectives = list(weights)
    else:
        raise fail(source, "objective", "expected [index, index] (multi-objective) or {index: weight, ...}")
    if weights is None and sampler != "nsga2":
        raise fail(source, "sampler", f"{sampler} is for a scalar objective ({{index: weight}}); "
                                       "two objectives take nsga2")
    statistic = data.get("statistic", "mean")
    if isinstance(statistic, dict) and set(statistic) == {"quantile"}:
        q = finite_number(source, "statistic.quantile", statistic["quantile"])
        if not 0 < q < 1:
            raise fail(source, "statistic.quantile", f"must be in (0, 1), got {q}")
        statistic = f"q{q:g}"
    elif statistic != "mean":
        raise fail(source, "statistic", "expected mean or {quantile: q}")

    # The plants: the same vary/lhs as a sweep spec, each scenario one plant.
    plants_spec = data.get("plants") or {}
    if not isinstance(plants_spec, dict) or set(plants_spec) - {"vary", "lhs"}:
        raise fail(source, "plants", "expected {vary: {...}, lhs: {samples: N, seed: S}}")
    trials = _int(source, "trials", data.get("trials", 40), 1)
    _, plants = expand_vary(source, base, plants_spec.get("vary"), plants_spec.get("lhs"), prefix="plants.",
                            per=trials, unit="trials")

    space_spec = data.get("space")
    if not isinstance(space_spec, dict) or not space_spec:
        raise fail(source, "space",
                    "expected a mapping of gain key path to {uniform|loguniform|integers: [lo, hi]}")
    space: list[Dimension] = []
    for key, entry in space_spec.items():
        where = f"space.{key}"
        try:
            targets = paths.expand(base, paths.parse(str(key)))
        except paths.PathError as exc:
            raise fail(source, where, str(exc)) from None
        if not (isinstance(entry, dict) and len(entry) == 1):
            raise fail(source, where,
                        "expected {uniform: [lo, hi]}, {loguniform: [lo, hi]} or {integers: [lo, hi]}")
        (kind, arg), = entry.items()
        if kind not in DISTRIBUTIONS or kind == "normal":
            raise fail(source, where, f"unknown kind {kind!r} (uniform, loguniform or integers)")
        lo, hi = check_distribution(source, f"{where}.{kind}", kind, arg)
        for t in targets:
            like = paths.get(base, t)
            if isinstance(like, bool) or not isinstance(like, int | float):
                raise fail(source, where, f"{paths.show(t)} is not a number in the config (it is {like!r})")
            if isinstance(like, int) and kind != "integers":
                raise fail(source, where, f"{paths.show(t)} is an integer in the config: use integers")
            space.append(Dimension(paths.show(t), kind, lo, hi, like))
    names = [d.path for d in space]
    clash = sorted(set(names) & {k for p in plants for k in p})
    if clash:
        raise fail(source, f"space.{clash[0]}", "is also varied over the plants")
    duration = data.get("duration")
    if duration is not None and finite_number(source, "duration", duration) <= 0:
        raise fail(source, "duration", f"must be > 0 s, got {duration}")
    spec = TuneSpec(
        name=str(data.get("name") or Path(source).stem), source=source, text=text, base=base,
        controller=controller, duration=None if duration is None else float(duration),
        trials=trials, sampler=sampler, objectives=objectives,
        weights=weights, statistic=statistic,
        population=_int(source, "population", data.get("population", 12), 2),
        seed=_int(source, "seed", data.get("seed", 0), 0), plants=plants, space=space,
        stall_timeout_s=finite_number(source, "stall_timeout_s", data.get("stall_timeout_s", 900.0)))
    _validate_corners(spec)
    return spec


def _validate_corners(spec: TuneSpec) -> None:
    """The space's two corners on every plant must be configs the rig accepts (a bound nobody may set)."""
    from rig.config import ConfigError
    from rig.loading import config_from_dict

    from .spec import config_mapping

    for corner in ("lo", "hi"):
        gains = {d.path: _cast(d, getattr(d, corner)) for d in spec.space}
        for i, plant in enumerate(spec.plants):
            try:
                config_from_dict(config_mapping(spec.base, {**plant, **gains}, spec.controller), "config")
            except ConfigError as exc:
                problems = "; ".join(line.strip() for line in str(exc).splitlines()[1:]) or str(exc)
                raise SpecError(f"{spec.source}: space: the {corner} corner on plant {i} is refused by the "
                                f"config: {problems}") from None


def _cast(d: Dimension, v: float) -> Any:
    return int(v) if d.kind == "integers" else float(v)


def _score(spec: TuneSpec, per_plant: list[dict[str, Any]]) -> dict[str, float]:
    """The statistic over the plants of each index (eq.-free: Section 7.2's indices, aggregated)."""
    out = {}
    for k in INDICES:
        vals = np.array([r[k] for r in per_plant], dtype=float)
        if spec.statistic == "mean":
            out[k] = float(vals.mean())
        else:
            out[k] = float(np.quantile(vals, float(spec.statistic[1:])))
    return out


def _values(spec: TuneSpec, agg: dict[str, float]) -> list[float]:
    if spec.multi:
        return [agg[k] for k in spec.objectives]
    return [sum(w * agg[k] for k, w in spec.weights.items())]


def _sampler(spec: TuneSpec):
    import optuna

    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=spec.population, seed=spec.seed)
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=spec.seed, n_startup_trials=min(10, max(2, spec.trials // 4)))
    return optuna.samplers.CmaEsSampler(seed=spec.seed, warn_independent_sampling=False)


def _distribution(d: Dimension):
    import optuna

    if d.kind == "integers":
        return optuna.distributions.IntDistribution(int(d.lo), int(d.hi))
    return optuna.distributions.FloatDistribution(d.lo, d.hi, log=d.kind == "loguniform")


def storage_url(folder: Path) -> str:
    return f"sqlite:///{(folder / DB_NAME).resolve()}"


@dataclass(frozen=True)
class TuneOutcome:
    folder: Path
    study_name: str
    chosen: dict[str, Any]  # params, indices, trial number
    baseline: dict[str, Any] | None
    files: list[Path]


def new_folder(out: Path, name: str, text: str) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    folder = out / f"{stamp}-{name}"
    n = 1
    while folder.exists():
        n += 1
        folder = out / f"{stamp}-{name}-{n}"
    folder.mkdir(parents=True)
    (folder / "spec.yaml").write_text(text, encoding="utf-8")
    return folder


def tune(spec: TuneSpec, folder: Path, *, workers: int | None = None, scheduler: str | None = None,
         progress: bool = True, resume: bool = False) -> TuneOutcome:
    """Run (or finish) the study in folder's SQLite and write pareto.png and tuned.yaml."""
    import optuna

    from .progress import CampaignProgress

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(storage_url(folder), engine_kwargs={"connect_args": {"timeout": 30}})
    directions = ["minimize"] * (2 if spec.multi else 1)
    study = optuna.create_study(study_name=spec.name, storage=storage, sampler=_sampler(spec),
                                directions=directions, load_if_exists=resume)
    if not resume:
        study.set_user_attr("spec", spec.text)
        study.set_user_attr("objectives", spec.objectives)
        base_params = {d.path: d.base_value for d in spec.space}
        if all(d.lo <= d.base_value <= d.hi for d in spec.space):  # Table 3's gains, scored the same way
            study.enqueue_trial(base_params, user_attrs={"baseline": True})
    # A trial interrupted with the campaign process is failed, not left running; resume makes new ones.
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        storage.set_trial_user_attr(t._trial_id, "interrupted", True)
        storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    done = sum(1 for t in study.get_trials(deepcopy=False, states=finished)
               if not t.user_attrs.get("interrupted"))
    todo = max(0, spec.trials - done)
    dists = {d.path: _distribution(d) for d in spec.space}
    bar = CampaignProgress(spec.trials, done=done, label="trials", enabled=progress, every=5)
    try:
        if todo:
            with executor.connect(workers, scheduler) as client:
                n_workers = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
                in_flight = max(1, math.ceil(2 * n_workers / len(spec.plants)))
                _loop(spec, study, dists, client, todo, in_flight, bar)
    finally:
        bar.close()
    return _report(spec, study, folder)


def _loop(spec: TuneSpec, study, dists, client, todo: int, in_flight: int, bar) -> None:
    import optuna
    from distributed import wait
    from distributed.client import FIRST_COMPLETED

    stamp = f"{os.getpid()}-{time.time_ns()}"
    futures: dict[Any, tuple[int, int]] = {}  # future -> (trial number, plant index)
    open_trials: dict[int, dict[str, Any]] = {}  # number -> {"trial", "results", "failed"}
    asked = 0

    def ask() -> None:
        nonlocal asked
        trial = study.ask(dists)
        asked += 1
        gains = {d.path: _cast(d, trial.params[d.path]) for d in spec.space}
        open_trials[trial.number] = {"trial": trial, "results": {}, "failed": None}
        for i, plant in enumerate(spec.plants):
            task = executor.Task(f"t{trial.number:04d}-p{i:03d}", spec.controller, {**plant, **gains},
                                 spec.base, spec.duration, None)
            fut = client.submit(executor.run_task, task, key=f"rig-trial-{task.run_id}-{stamp}", pure=False)
            futures[fut] = (trial.number, i)

    while asked < todo and len(open_trials) < in_flight:
        ask()
    while futures:
        try:
            done, _ = wait(list(futures), timeout=spec.stall_timeout_s, return_when=FIRST_COMPLETED)
        except TimeoutError:
            raise executor.ClusterError(f"no run finished within {spec.stall_timeout_s:g} s: does the "
                                        "scheduler have workers?") from None
        for fut in done:
            number, i = futures.pop(fut)
            entry = open_trials[number]
            if fut.status == "finished":
                r = fut.result()
                entry["results"][i] = r
                if not r["ok"] and entry["failed"] is None:
                    entry["failed"] = f"plant {i}: {r['stop']}"
            else:
                entry["failed"] = f"plant {i}: {type(fut.exception()).__name__}: {fut.exception()}"
                entry["results"][i] = None
            fut.release()
            if len(entry["results"]) == len(spec.plants):
                trial = entry["trial"]
                del open_trials[number]
                if entry["failed"] is None:
                    per = [entry["results"][j] for j in range(len(spec.plants))]
                    agg = _score(spec, per)
                    for k, v in agg.items():
                        trial.set_user_attr(k, v)
                    trial.set_user_attr("per_plant", [{k: r[k] for k in INDICES} for r in per])
                    study.tell(trial, _values(spec, agg))
                else:
                    trial.set_user_attr("failed", entry["failed"])
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                bar.update(failed=entry["failed"] is not None)
                while asked < todo and len(open_trials) < in_flight:
                    ask()


def _objective_values(spec: TuneSpec, t) -> list[float]:
    return _values(spec, {k: t.user_attrs[k] for k in INDICES})


def choose(spec: TuneSpec, study) -> Any:
    """The trial to recommend: the scalar best; on a Pareto front, the trial nearest the ideal point after
    dividing each objective by the base gains' value (or by the front's best when there is no baseline)."""
    if not spec.multi:
        return study.best_trial
    front = study.best_trials
    base = _baseline(study)
    scale = np.array(base.values) if base is not None else np.min([t.values for t in front], axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    return min(front, key=lambda t: float(np.linalg.norm(np.array(t.values) / scale)))


def _baseline(study):
    import optuna

    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        if t.user_attrs.get("baseline"):
            return t
    return None


def _report(spec: TuneSpec, study, folder: Path) -> TuneOutcome:
    import optuna

    from .plots import PlotsUnavailable, plot_pareto

    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if not complete:
        raise SpecError(f"{spec.source}: no trial completed (every one was stopped by a safety check or "
                        "failed): widen or move the space")
    best = choose(spec, study)
    base = _baseline(study)
    files = []
    x_key, y_key = (spec.objectives if spec.multi else ("L2_rad", "E_tau_Nms"))
    points = np.array([[t.user_attrs[x_key], t.user_attrs[y_key]] for t in complete])
    front_trials = study.best_trials if spec.multi else _front_2d(complete, x_key, y_key)
    front = np.array([[t.user_attrs[x_key], t.user_attrs[y_key]] for t in front_trials])
    try:
        files.append(plot_pareto(
            points, front, (f"{x_key} ({spec.statistic} over {len(spec.plants)} plants)", y_key),
            folder / "pareto.png",
            baseline=None if base is None else (base.user_attrs[x_key], base.user_attrs[y_key]),
            chosen=(best.user_attrs[x_key], best.user_attrs[y_key])))
    except PlotsUnavailable:
        pass
    params = {d.path: _cast(d, best.params[d.path]) for d in spec.space}
    chosen = {"trial": best.number, "params": params, "indices": {k: best.user_attrs[k] for k in INDICES}}
    baseline = None if base is None else {"trial": base.number,
                                          "indices": {k: base.user_attrs[k] for k in INDICES}}
    files.append(write_config(spec, folder / "tuned.yaml", chosen, baseline))
    (folder / "tuned.json").write_text(json.dumps({"chosen": chosen, "baseline": baseline,
                                                   "statistic": spec.statistic, "plants": len(spec.plants)},
                                                  indent=2) + "\n", encoding="utf-8")
    files.append(folder / "tuned.json")
    return TuneOutcome(folder, spec.name, chosen, baseline, files)


def _front_2d(trials, x_key: str, y_key: str) -> list:
    pts = [(t.user_attrs[x_key], t.user_attrs[y_key], t) for t in trials]
    return [t for x, y, t in pts if not any(x2 <= x and y2 <= y and (x2 < x or y2 < y) for x2, y2, _ in pts)]


def write_config(spec: TuneSpec, path: Path, chosen: dict[str, Any], baseline: dict[str, Any] | None) -> Path:
    """The base config with the chosen gains written in: `rig run --config tuned.yaml` runs them."""
    from rig.loading import config_from_dict

    from .spec import config_mapping

    mapping = config_mapping(spec.base, chosen["params"], spec.controller)
    config_from_dict(mapping, str(path))  # what we hand over must load
    ind = chosen["indices"]
    lines = [f"# rig tune {spec.source}: trial {chosen['trial']} of study {spec.name!r}, controller "
             f"{spec.controller}",
             f"# {spec.statistic} over {len(spec.plants)} sampled plants: "
             + ", ".join(f"{k} {ind[k]:.5g}" for k in INDICES)]
    if baseline is not None:
        lines.append("# the base gains on the same plants: "
                     + ", ".join(f"{k} {baseline['indices'][k]:.5g}" for k in INDICES))
    lines.append("# tuned: " + ", ".join(f"{k} = {v:.6g}" for k, v in chosen["params"].items()))
    path.write_text("\n".join(lines) + "\n" + yaml.safe_dump(mapping, sort_keys=False), encoding="utf-8")
    return path

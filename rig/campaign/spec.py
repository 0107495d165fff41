"""A campaign spec: which controllers, which base config, what varies, and the runs that follow from it.

What varies is a mapping from config key path to one of
- a list of values,                          `control.p: [1.0, 2.5, 5.0]`
- a grid, `{grid: [start, stop, num]}` (numpy.linspace, ends included) or `{range: [start, stop, step]}`
  (integers, stop excluded, for seeds),
- a distribution, `{uniform: [lo, hi]}`, `{loguniform: [lo, hi]}`, `{normal: [mean, std]}` or
  `{integers: [lo, hi]}` (both ends included).
Lists and grids combine as a full product; the distributions are sampled together by one Latin hypercube
(`lhs: {samples: N, seed: S}`, scipy.stats.qmc) and each sample is crossed with every product point. A
*scenario* is one such combination; every controller runs every scenario, so controllers are compared on
the same plants and seeds (common random numbers). Every run's config is validated before anything runs.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rig.config import DEFAULT_CONFIG, ConfigError
from rig.errors import RigError
from rig.experiment.table4 import CONTROLLERS
from rig.loading import config_from_dict, load_config
from rig.yamlfile import Refused, parse_yaml, read_text, yaml_problem

from . import paths

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers")
GRIDS = ("grid", "range")
TOP_KEYS = {"name", "base", "controllers", "duration", "vary", "lhs", "stall_timeout_s"}
# The most runs one spec may make: about a day of runs on two workers at the measured 100-330 runs/min
# (docs/campaigns.md), and every run's config is validated (~15 ms each) before anything runs. Counted from
# the sizes before anything is built: a 1000**3 grid once took 3.8 GB before failing.
MAX_RUNS = 100_000


class SpecError(RigError):
    """A spec that cannot run; the message names the spec file and the key path in it."""


@dataclass(frozen=True)
class Run:
    run_id: str
    scenario: int
    controller: str
    values: dict[str, Any]  # canonical key path -> value


@dataclass
class Plan:
    """Everything a campaign needs, derived from the spec: the base mapping and every run."""

    name: str
    source: str
    text: str
    base: dict
    controllers: list[str]
    duration: float | None
    parameters: list[str]  # the varied key paths, one column each
    runs: list[Run] = field(default_factory=list)
    stall_timeout_s: float = 900.0


def fail(source: str, where: str, what: str) -> SpecError:
    return SpecError(f"{source}: {where}: {what}")


def finite_number(source: str, where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise fail(source, where, f"expected a finite number, got {v!r}")
    return float(v)


def _pair(source: str, where: str, v: Any, n: int = 2) -> list[float]:
    if not isinstance(v, list) or len(v) != n:
        raise fail(source, where, f"expected a list of {n} numbers, got {v!r}")
    return [finite_number(source, f"{where}[{i}]", x) for i, x in enumerate(v)]


def _typed(source: str, where: str, like: Any, v: Any) -> Any:
    """v as the type of the base config's value at that path (int stays int, float stays float)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(like, bool):
        if not isinstance(v, bool):
            raise fail(source, where, f"expected true or false (the config's value there), got {v!r}")
        return v
    if isinstance(like, int):
        if isinstance(v, bool) or not isinstance(v, int | float) or not float(v).is_integer():
            raise fail(source, where, f"expected an integer (the config's value there is {like!r}), "
                                       f"got {v!r}")
        return int(v)
    if isinstance(like, float):
        return finite_number(source, where, v)
    return v  # a list, a string or null: the config validation judges it


def _grid_values(source: str, where: str, kind: str, arg: Any) -> list[Any]:
    if kind == "grid":
        start, stop, num = _pair(source, where, arg, 3)
        if not float(num).is_integer() or num < 1:
            raise fail(source, where, f"bad range: num must be a whole number >= 1, got {arg[2]!r}")
        if num > 1 and not start < stop:
            raise fail(source, where, f"bad range: start must be below stop, got [{start}, {stop}]")
        return [float(x) for x in np.linspace(start, stop, int(num))]
    # range: integers
    if not isinstance(arg, list) or len(arg) not in (2, 3) or not all(
            isinstance(x, int) and not isinstance(x, bool) for x in arg):
        raise fail(source, where, f"range takes [start, stop] or [start, stop, step] as integers, "
                                   f"got {arg!r}")
    if len(arg) == 3 and arg[2] == 0:
        raise fail(source, where, "bad range: step must not be 0")
    if not range_size(arg):
        raise fail(source, where, f"bad range: range{tuple(arg)} is empty")
    return list(range(*arg))


def range_size(arg: list[int]) -> int:
    """How many integers range(*arg) holds, for any size (len() of a range beyond sys.maxsize overflows)."""
    start, stop, step = (*arg, 1) if len(arg) == 2 else arg
    n = (stop - start + step - (1 if step > 0 else -1)) // step
    return max(0, n)


def _entry_size(entry: Any) -> int:
    """The number of values a vary entry gives, from its sizes alone (a malformed one counts 1: it is named
    where it is read)."""
    if isinstance(entry, list):
        return len(entry)
    if not (isinstance(entry, dict) and len(entry) == 1):
        return 1
    (kind, arg), = entry.items()
    if kind == "grid":
        if isinstance(arg, list) and len(arg) == 3 and isinstance(arg[2], int | float) \
                and not isinstance(arg[2], bool) and math.isfinite(arg[2]) and arg[2] >= 1:
            return int(arg[2])
        return 1
    if kind == "range" and isinstance(arg, list) and len(arg) in (2, 3) and all(
            isinstance(x, int) and not isinstance(x, bool) for x in arg) and (len(arg) == 2 or arg[2]):
        return range_size(arg)
    return 1


def check_size(source: str, where: str, scenarios: int, per: int, unit: str) -> None:
    """Refuse a spec that would make more than MAX_RUNS runs, before any of them is built."""
    runs = scenarios * per
    if runs > MAX_RUNS:
        raise fail(source, where, f"{_count(scenarios)} scenarios x {_count(per)} {unit} = {_count(runs)} "
                                  f"runs, beyond the {MAX_RUNS} runs a spec may make (docs/config.md)")


def _count(n: int) -> str:
    return str(n) if n < 10**12 else f"{float(n):.3g}" if n < 10**300 else f"~1e+{len(str(n)) - 1}"


def check_distribution(source: str, where: str, kind: str, arg: Any) -> tuple[float, float]:
    a, b = _pair(source, where, arg)
    if kind in ("uniform", "integers") and not a < b:
        raise fail(source, where, f"bad range: {kind} needs lo < hi, got [{a}, {b}]")
    if kind == "loguniform" and not 0 < a < b:
        raise fail(source, where, f"bad range: loguniform needs 0 < lo < hi, got [{a}, {b}]")
    if kind == "normal" and not b > 0:
        raise fail(source, where, f"bad range: normal needs std > 0, got {b}")
    if kind == "integers" and not (a.is_integer() and b.is_integer()):
        raise fail(source, where, f"integers needs whole numbers, got [{a}, {b}]")
    return a, b


def from_unit(kind: str, a: float, b: float, u: np.ndarray) -> np.ndarray:
    """Map uniform [0, 1) samples onto the distribution (inverse CDF), so a Latin hypercube stays one."""
    if kind == "uniform":
        return a + u * (b - a)
    if kind == "loguniform":
        return np.exp(math.log(a) + u * (math.log(b) - math.log(a)))
    if kind == "normal":
        from scipy.stats import norm

        return norm.ppf(u, loc=a, scale=b)
    return np.floor(a + u * (b - a + 1)).astype(int)  # integers, both ends


def latin_hypercube(dims: int, samples: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    return qmc.LatinHypercube(d=dims, seed=np.random.default_rng(seed)).random(samples)


def load_base(source: str, spec_dir: Path, base: Any) -> dict:
    if base is None:
        path = DEFAULT_CONFIG
    elif isinstance(base, str):
        path = Path(base)
        if not path.is_absolute():
            path = spec_dir / path
    else:
        raise fail(source, "base", f"expected the path of a config YAML, got {base!r}")
    try:
        cfg = load_config(path)  # a config on bases of its own too: the one mechanism (rig.compose)
    except ConfigError as exc:
        raise SpecError(f"{source}: base: {exc}") from None
    return cfg.model_dump(mode="json")  # every default written out, so every key path exists


def load_spec(path: str | Path) -> Plan:
    p = Path(path)
    return plan_from_text(read_text(p, "campaign spec", SpecError), str(p), p.resolve().parent)


def read_mapping(text: str, source: str) -> dict:
    """The spec's top-level mapping, read by the rules of every YAML file (rig.yamlfile); one line naming
    where it broke otherwise."""
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as exc:
        hint = "" if isinstance(exc, Refused) else (" (in a {flow: mapping} quote a key with [ ], or write "
                                                    "the index as .0)")
        raise SpecError(f"{source}: {yaml_problem(exc)}{hint}") from None
    if not isinstance(data, dict):
        raise SpecError(f"{source}: expected a mapping at the top level")
    return data


def plan_from_text(text: str, source: str, spec_dir: Path) -> Plan:
    """Parse, expand and validate every run; the first problem is one SpecError naming its key path."""
    data = read_mapping(text, source)
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise fail(source, unknown[0], f"unknown key (a spec has {', '.join(sorted(TOP_KEYS))})")
    base = load_base(source, spec_dir, data.get("base"))
    controllers = data.get("controllers", list(CONTROLLERS))
    if not isinstance(controllers, list) or not controllers:
        raise fail(source, "controllers", f"expected a non-empty list of {', '.join(CONTROLLERS)}")
    for i, c in enumerate(controllers):
        if c not in CONTROLLERS:
            raise fail(source, f"controllers[{i}]",
                        f"unknown controller {c!r} (one of {', '.join(CONTROLLERS)})")
    duration = data.get("duration")
    if duration is not None:
        duration = finite_number(source, "duration", duration)
        if duration <= 0:
            raise fail(source, "duration", f"must be > 0 s, got {duration}")
    stall = finite_number(source, "stall_timeout_s", data.get("stall_timeout_s", 900.0))
    if stall <= 0:
        raise fail(source, "stall_timeout_s", f"must be > 0 s, got {stall}")

    parameters, scenarios = expand_vary(source, base, data.get("vary"), data.get("lhs"), per=len(controllers))
    if "control.controller" in parameters:
        raise fail(source, "vary.control.controller", "list the controllers under controllers: instead")

    plan = Plan(name=str(data.get("name") or Path(source).stem), source=source, text=text, base=base,
                controllers=list(controllers), duration=duration, parameters=parameters,
                stall_timeout_s=stall)
    for scenario, values in enumerate(scenarios):
        _validate(plan, scenario, values)
        for c in plan.controllers:
            plan.runs.append(Run(f"{len(plan.runs):05d}", scenario, c, values))
    return plan


def expand_vary(source: str, base: dict, vary: Any, lhs: Any, prefix: str = "", per: int = 1,
                unit: str = "controllers") -> tuple[list[str], list[dict[str, Any]]]:
    """The varied key paths and every scenario's values: the product of lists and grids, each point crossed
    with every Latin-hypercube sample of the distributions. Each scenario makes `per` runs (its `unit`);
    more than MAX_RUNS in all is refused from the sizes, before anything is built."""
    vary = vary or {}
    if not isinstance(vary, dict):
        raise fail(source, f"{prefix}vary", "expected a mapping of config key path to values")
    sizes = [_entry_size(entry) for entry in vary.values()]
    n_samples = lhs.get("samples") if isinstance(lhs, dict) else None
    if not isinstance(n_samples, int) or isinstance(n_samples, bool) or n_samples < 1:
        n_samples = 1  # absent or malformed: named below, where the distributions are read
    check_size(source, f"{prefix}vary", math.prod(sizes) * n_samples, per, unit)
    product: list[tuple[list[str], list[list[Any]]]] = []  # (paths, value per point per path)
    sampled: list[tuple[str, str, float, float, Any]] = []  # (path, kind, a, b, base value)
    for key, entry in vary.items():
        where = f"{prefix}vary.{key}"
        try:
            targets = paths.expand(base, paths.parse(str(key)))
        except paths.PathError as exc:
            raise fail(source, where, str(exc)) from None
        names = [paths.show(t) for t in targets]
        likes = [paths.get(base, t) for t in targets]
        if isinstance(entry, list):
            if not entry:
                raise fail(source, where, "an empty list gives no runs")
            points = [[_typed(source, f"{where}[{i}]", like, v) for like in likes]
                      for i, v in enumerate(entry)]
            product.append((names, points))
        elif isinstance(entry, dict) and len(entry) == 1:
            (kind, arg), = entry.items()
            if kind in GRIDS:
                values = _grid_values(source, where, kind, arg)
                points = [[_typed(source, f"{where}.{kind}", like, v) for like in likes] for v in values]
                product.append((names, points))
            elif kind in DISTRIBUTIONS:
                a, b = check_distribution(source, f"{where}.{kind}", kind, arg)
                for name, like in zip(names, likes, strict=True):
                    if isinstance(like, int) and not isinstance(like, bool) and kind != "integers":
                        raise fail(source, f"{where}.{kind}",
                                    f"{name} is an integer in the config: use integers: [lo, hi]")
                    if not isinstance(like, int | float) or isinstance(like, bool):
                        raise fail(source, f"{where}.{kind}",
                                    f"{name} is not a number in the config (it is {like!r})")
                    sampled.append((name, kind, a, b, like))
            else:
                raise fail(source, where,
                            f"unknown kind {kind!r} (one of {', '.join(GRIDS + DISTRIBUTIONS)}, or a list)")
        else:
            raise fail(source, where, "expected a list of values or one of {grid: ...}, {range: ...}, "
                                       + ", ".join(f"{{{d}: [a, b]}}" for d in DISTRIBUTIONS))

    samples: list[dict[str, Any]] = [{}]
    if sampled:
        if not isinstance(lhs, dict) or set(lhs) - {"samples", "seed"} or "samples" not in lhs:
            raise fail(source, f"{prefix}lhs", "distributions need lhs: {samples: N, seed: S}")
        n, seed = lhs["samples"], lhs.get("seed", 0)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise fail(source, f"{prefix}lhs.samples", f"expected a whole number >= 1, got {n!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise fail(source, f"{prefix}lhs.seed", f"expected a whole number >= 0, got {seed!r}")
        u = latin_hypercube(len(sampled), n, seed)
        cols = [from_unit(kind, a, b, u[:, j]) for j, (_, kind, a, b, _) in enumerate(sampled)]
        samples = [{name: _typed(source, f"{prefix}vary.{name}", like, cols[j][i])
                    for j, (name, _, _, _, like) in enumerate(sampled)} for i in range(n)]
    elif lhs is not None:
        raise fail(source, f"{prefix}lhs", "given, but nothing in vary is a distribution")

    parameters = [n for names, _ in product for n in names] + [s[0] for s in sampled]
    if len(set(parameters)) != len(parameters):
        dup = next(p for p in parameters if parameters.count(p) > 1)
        raise fail(source, f"{prefix}vary.{dup}", "varied twice")

    scenarios = []
    for combo in itertools.product(*[points for _, points in product]):
        fixed: dict[str, Any] = {}
        for (names, _), point in zip(product, combo, strict=True):
            fixed.update(zip(names, point, strict=True))
        scenarios += [{**fixed, **sample} for sample in samples]
    return parameters, scenarios


def config_mapping(base: dict, values: dict[str, Any], controller: str) -> dict:
    """The config mapping of one run: the base with the varied values and the controller written in."""
    sets = {paths.parse(k): v for k, v in values.items()}
    sets[("control", "controller")] = controller
    return paths.with_values(base, sets)


def _validate(plan: Plan, scenario: int, values: dict[str, Any]) -> None:
    for c in plan.controllers:
        try:
            config_from_dict(config_mapping(plan.base, values, c), "config")
        except ConfigError as exc:
            problems = [line.strip() for line in str(exc).splitlines()[1:]] or [str(exc)]
            shown = ", ".join(f"{k} = {v!r}" for k, v in values.items()) or "the base config"
            raise SpecError(f"{plan.source}: vary: scenario {scenario} ({shown}) under {c} is refused by the "
                            f"config: {'; '.join(problems)}") from None

"""What a campaign's runs say: per controller the median and 95 % interval of each index, how often each
controller ranks first, and which varied parameter moves each index most.

Only runs that completed count (a run a safety check stopped has indices over part of the experiment);
their number is reported. Rankings compare controllers within one scenario (same plant, same seed), and
only scenarios where every controller completed are ranked.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rig.experiment.table4 import LABELS

from .store import INDICES, Store

UNITS = {"L2_rad": "rad", "E_tau_Nms": "N·m·s", "E_lambda": "N·s + N·m·s"}
# Table 4's two Case 1 / Case 2 pairs (Section 5): the same approximator, known model part or not.
CASE_PAIRS = (("nn1", "nn2"), ("fs1", "fs2"))
LABEL_PARAMETERS = {"seed"}


@dataclass
class Report:
    text: str
    stats: dict[str, Any]
    files: list[Path] = field(default_factory=list)


def interval(values: np.ndarray) -> tuple[float, float, float]:
    """Median and the central 95 % of the values (2.5th and 97.5th percentiles)."""
    lo, med, hi = np.percentile(values, [2.5, 50.0, 97.5])
    return float(med), float(lo), float(hi)


def wilson(k: float, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n: honest at 0 and at n, where k/n alone says 'never'
    or 'always'."""
    if n == 0:
        return (math.nan, math.nan)
    from scipy.stats import binomtest

    ci = binomtest(int(round(k)), n).proportion_ci(confidence_level=0.95, method="wilson")
    return (float(ci.low), float(ci.high))


def _numeric(values: list[Any]) -> np.ndarray | None:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        return None
    return arr if np.all(np.isfinite(arr)) and np.ptp(arr) > 0 else None


def analyse(rows: list[dict[str, Any]], controllers: list[str], parameters: list[str]) -> dict[str, Any]:
    ok = [r for r in rows if r["ok"] == 1 and all(r[k] is not None for k in INDICES)]
    per: dict[str, Any] = {}
    for c in controllers:
        mine = [r for r in ok if r["controller"] == c]
        entry: dict[str, Any] = {"completed": len(mine),
                                 "stopped": sum(1 for r in rows if r["controller"] == c and r["ok"] == 0)}
        for k in INDICES:
            vals = np.array([r[k] for r in mine], dtype=float)
            entry[k] = interval(vals) if vals.size else (math.nan,) * 3
        per[c] = entry

    by_scenario: dict[int, dict[str, dict]] = {}
    for r in ok:
        by_scenario.setdefault(r["scenario"], {})[r["controller"]] = r
    full = [s for s in by_scenario.values() if all(c in s for c in controllers)]
    first = {k: dict.fromkeys(controllers, 0.0) for k in INDICES}
    for s in full:
        for k in INDICES:
            first[k][min(controllers, key=lambda c, k=k: s[c][k])] += 1
    first_ci = {k: {c: wilson(n, len(full)) for c, n in v.items()} for k, v in first.items()}
    if full:
        first = {k: {c: n / len(full) for c, n in v.items()} for k, v in first.items()}
    pairs = {}
    for a, b in CASE_PAIRS:
        if a in controllers and b in controllers and full:
            pairs[f"E_tau {b} < {a}"] = sum(s[b]["E_tau_Nms"] < s[a]["E_tau_Nms"] for s in full) / len(full)
    if all(a in controllers and b in controllers for a, b in CASE_PAIRS) and full:
        pairs["E_tau Case 2 < Case 1 (both pairs)"] = sum(
            all(s[b]["E_tau_Nms"] < s[a]["E_tau_Nms"] for a, b in CASE_PAIRS) for s in full) / len(full)

    corr: dict[str, dict[str, dict[str, float]]] = {}
    from scipy.stats import spearmanr

    for c in controllers:
        mine = [r for r in ok if r["controller"] == c]
        corr[c] = {}
        for k in INDICES:
            y = np.array([r[k] for r in mine], dtype=float)
            corr[c][k] = {}
            for p in parameters:
                if p in LABEL_PARAMETERS:  # a seed names a noise sequence; its size means nothing
                    continue
                x = _numeric([r[p] for r in mine])
                if x is None or len(y) < 3 or np.ptp(y) == 0:
                    continue
                rho = spearmanr(x, y).statistic
                if np.isfinite(rho):
                    corr[c][k][p] = float(rho)
    pairs_ci = {name: wilson(p * len(full), len(full)) for name, p in pairs.items()}
    return {"per_controller": per, "scenarios_ranked": len(full), "scenarios": len(by_scenario),
            "p_first": first, "p_first_ci": first_ci, "case_pairs_ci": pairs_ci, "case_pairs": pairs,
            "spearman": corr}


def format_report(stats: dict[str, Any], controllers: list[str]) -> str:
    lines = ["median [95 % interval] over the completed runs of each controller"]
    head = f"{'':<8}" + "".join(f"{k + ' [' + UNITS[k] + ']':>32}" for k in INDICES) + f"{'runs':>7}"
    lines.append(head)
    for c in controllers:
        e = stats["per_controller"][c]
        cells = "".join(f"{f'{e[k][0]:.4f} [{e[k][1]:.4f}, {e[k][2]:.4f}]':>32}" for k in INDICES)
        extra = f" ({e['stopped']} stopped)" if e["stopped"] else ""
        lines.append(f"{LABELS.get(c, c):<8}{cells}{e['completed']:>7}{extra}")
    n = stats["scenarios_ranked"]
    lines.append("")
    lines.append(f"P(ranks first) [95 % Wilson interval], over {n} scenarios where every controller "
                 "completed")
    lines.append(f"{'':<8}" + "".join(f"{k:>22}" for k in INDICES))
    for c in controllers:
        cells = []
        for k in INDICES:
            lo, hi = stats["p_first_ci"][k][c]
            share = stats["p_first"][k][c]
            cells.append(f"{f'{share:.2f} [{lo:.2f}, {hi:.2f}]':>22}")
        lines.append(f"{LABELS.get(c, c):<8}" + "".join(cells))
    if stats["case_pairs"]:
        lines.append("")
        lines.append("Case 1 / Case 2 torque pattern (Table 4: Case 2 spends less torque), "
                     "share of scenarios")
        for name, p in stats["case_pairs"].items():
            lo, hi = stats["case_pairs_ci"][name]
            lines.append(f"  P({name}) = {p:.2f} [{lo:.2f}, {hi:.2f}]")
    strongest = []
    for c in controllers:
        for k in INDICES:
            rhos = stats["spearman"][c][k]
            if rhos:
                p, rho = max(rhos.items(), key=lambda kv: abs(kv[1]))
                strongest.append(f"  {LABELS.get(c, c):<6} {k:<10} {p} (Spearman {rho:+.2f})")
    if strongest:
        lines.append("")
        lines.append("the varied parameter that moves each index most (rank correlation)")
        lines += strongest
    return "\n".join(lines)


def summarize(folder: Path, *, plots: bool = True) -> Report:
    """Analyse the campaign at folder; write summary.txt, summary.json, runs.csv and the PNGs."""
    store = Store.open(folder)
    try:
        controllers = store.meta_json("controllers")
        parameters = store.meta_json("parameters")
        rows = store.rows()
        csv_path = store.export_csv(folder / "runs.csv")
    finally:
        store.close()
    stats = analyse(rows, controllers, parameters)
    text = format_report(stats, controllers)
    files = [csv_path]
    (folder / "summary.txt").write_text(text + "\n", encoding="utf-8")
    (folder / "summary.json").write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    files += [folder / "summary.txt", folder / "summary.json"]
    if plots and rows:
        from .plots import PlotsUnavailable, plot_boxes, plot_ranking

        try:
            files.append(plot_boxes(rows, controllers, folder / "boxplots.png"))
            files.append(plot_ranking(stats, controllers, folder / "ranking.png"))
        except PlotsUnavailable as exc:
            text += f"\n(no PNGs: {exc})"
    return Report(text, stats, files)

"""The SQLite store (a result counted once) and the summary's statistics on runs whose answer is known."""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from rig.campaign.spec import plan_from_text
from rig.campaign.store import Store, StoreError
from rig.campaign.summary import analyse
from rig.config import DEFAULT_CONFIG

SPEC = f"base: {DEFAULT_CONFIG}\ncontrollers: [nom, fs1]\nvary:\n  seed: [0, 1, 2]\n"


def result(l2: float, ok: int = 1) -> dict:
    return {"ok": ok, "stop": "completed", "cycles": 4001, "L2_rad": l2, "E_tau_Nms": 0.5, "E_lambda": 0.7,
            "E_lambda_1": 0.3, "E_lambda_2": 0.4, "torque_clamps": 0, "wall_s": 1.0, "worker": "w",
            "versions": {"python": "3"}}


def test_a_result_arriving_twice_is_written_and_counted_once(tmp_path: Path) -> None:
    plan = plan_from_text(SPEC, "s.yaml", tmp_path)
    store = Store.create(tmp_path, plan)
    assert [r.run_id for r in store.todo()] == [r.run_id for r in plan.runs]
    assert store.record("00000", result(0.1)) is True
    assert store.record("00000", result(0.9)) is False  # Dask re-ran it after losing a finished worker
    assert store.record_error("00000", "late failure") is False
    assert store.record_error("00001", "KilledWorker: ...") is True
    c = store.counts()
    assert (c["done"], c["error"], c["pending"]) == (1, 1, 4)
    assert [r.run_id for r in store.todo()] == ["00001", "00002", "00003", "00004", "00005"]  # error retried
    store.close()
    # Another connection (what --resume opens) sees the same, from the file.
    db = sqlite3.connect(tmp_path / "campaign.sqlite")
    assert db.execute("SELECT L2_rad, status FROM runs WHERE run_id = '00000'").fetchone() == (0.1, "done")
    db.close()


def test_a_folder_is_a_campaign_once(tmp_path: Path) -> None:
    plan = plan_from_text(SPEC, "s.yaml", tmp_path)
    Store.create(tmp_path, plan).close()
    with pytest.raises(StoreError, match="use --resume"):
        Store.create(tmp_path, plan)
    with pytest.raises(StoreError, match="not a campaign folder"):
        Store.open(tmp_path / "elsewhere")


def test_csv_export_has_one_line_per_run_with_the_varied_values(tmp_path: Path) -> None:
    plan = plan_from_text(SPEC, "s.yaml", tmp_path)
    store = Store.create(tmp_path, plan)
    store.record("00003", result(0.25))
    lines = store.export_csv(tmp_path / "runs.csv").read_text().splitlines()
    store.close()
    assert lines[0].split(",")[:4] == ["run_id", "scenario", "controller", "seed"]
    assert len(lines) == 1 + 6
    assert lines[4].startswith("00003,1,fs1,1,done,") and ",0.25," in lines[4]


def rows_for(l2: dict[str, list[float]], params: list[float]) -> list[dict]:
    out = []
    for s, p in enumerate(params):
        for c, values in l2.items():
            out.append({"scenario": s, "controller": c, "ok": 1, "L2_rad": values[s], "E_tau_Nms": 1.0 + p,
                        "E_lambda": 2.0, "p": p})
    return out


def test_summary_medians_intervals_rank_first_and_correlation() -> None:
    n = 41
    p = np.linspace(0.0, 1.0, n)
    # fs1 below nom in 3 scenarios of 4; nom's L2 grows with the parameter, fs1's does not depend on it.
    nom = list(1.0 + p)
    fs1 = [1.5 if i % 4 == 0 else 0.5 for i in range(n)]
    stats = analyse(rows_for({"nom": nom, "fs1": fs1}, list(p)), ["nom", "fs1"], ["p"])
    med, lo, hi = stats["per_controller"]["nom"]["L2_rad"]
    assert med == 1.5 and math.isclose(lo, 1.025) and math.isclose(hi, 1.975)  # percentiles of 1 + p
    wins = sum(f < m for f, m in zip(fs1, nom, strict=True))
    assert stats["p_first"]["L2_rad"]["fs1"] == wins / n
    assert math.isclose(stats["p_first"]["L2_rad"]["nom"] + stats["p_first"]["L2_rad"]["fs1"], 1.0)
    assert stats["spearman"]["nom"]["L2_rad"]["p"] == 1.0
    assert abs(stats["spearman"]["fs1"]["L2_rad"]["p"]) < 0.2


def test_summary_ranks_only_scenarios_every_controller_completed() -> None:
    rows = rows_for({"nom": [1.0, 1.0], "fs1": [0.5, 2.0]}, [0.0, 1.0])
    rows[3]["ok"] = 0  # fs1 stopped by a check in scenario 1
    stats = analyse(rows, ["nom", "fs1"], ["p"])
    assert stats["scenarios_ranked"] == 1 and stats["p_first"]["L2_rad"]["fs1"] == 1.0
    assert stats["per_controller"]["fs1"]["completed"] == 1 and stats["per_controller"]["fs1"]["stopped"] == 1


def test_rank_first_carries_a_wilson_interval_that_is_not_certainty_at_n_of_n() -> None:
    rows = rows_for({"nom": [1.0] * 10, "fs1": [0.5] * 10}, list(np.linspace(0, 1, 10)))
    stats = analyse(rows, ["nom", "fs1"], ["p"])
    lo, hi = stats["p_first_ci"]["L2_rad"]["fs1"]
    assert stats["p_first"]["L2_rad"]["fs1"] == 1.0 and hi == 1.0
    assert 0.65 < lo < 0.75  # 10 of 10: Wilson's lower bound is 0.72, not 1

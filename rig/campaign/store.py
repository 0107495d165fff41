"""The campaign's SQLite database: the plan, and one row per run written the moment it completes.

Every planned run is inserted as `pending` before the campaign starts; a result turns its row `done`
(the run finished, whether it completed or a safety check stopped it: both are results) or `error` (the
task itself failed: retried on --resume). A row turns `done` once: a result that arrives a second time
(a task Dask re-ran after losing the worker that had finished it) changes nothing and is not counted.
Optuna's tables (rig tune) live in the same file under their own names.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rig.errors import RigError

from .spec import Plan, Run

DB_NAME = "campaign.sqlite"
# The indices and facts a run reports (executor.run_task), each a column.
RESULT_COLUMNS = ("ok", "stop", "cycles", "L2_rad", "E_tau_Nms", "E_lambda", "E_lambda_1", "E_lambda_2",
                  "torque_clamps", "wall_s", "worker", "versions")
INDICES = ("L2_rad", "E_tau_Nms", "E_lambda")


class StoreError(RigError):
    """A campaign folder or database that cannot be used."""


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _cell(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, list | dict) else v


class Store:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.db = sqlite3.connect(path, timeout=30.0)
        self.db.row_factory = sqlite3.Row

    # -- creating and opening ------------------------------------------------------------------
    @classmethod
    def create(cls, folder: Path, plan: Plan) -> Store:
        path = folder / DB_NAME
        if path.exists():
            raise StoreError(f"{path} exists already: use --resume {folder}")
        store = cls(path)
        params = "".join(f", {_q(p)}" for p in plan.parameters)
        results = "".join(f", {_q(c)}" for c in RESULT_COLUMNS)
        with store.db:
            store.db.execute("CREATE TABLE campaign (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            store.db.execute(
                f"CREATE TABLE runs (run_id TEXT PRIMARY KEY, scenario INTEGER NOT NULL, controller TEXT NOT"
                f" NULL{params}, status TEXT NOT NULL DEFAULT 'pending', error TEXT, finished TEXT,"
                f" values_json TEXT NOT NULL{results})")
            meta = {"name": plan.name, "source": plan.source, "spec": plan.text,
                    "base": json.dumps(plan.base), "controllers": json.dumps(plan.controllers),
                    "duration": json.dumps(plan.duration), "parameters": json.dumps(plan.parameters),
                    "stall_timeout_s": json.dumps(plan.stall_timeout_s),
                    "created": _dt.datetime.now().astimezone().isoformat(timespec="seconds")}
            store.db.executemany("INSERT INTO campaign VALUES (?, ?)", meta.items())
            cols = "run_id, scenario, controller, values_json" + params
            marks = ", ".join("?" * (4 + len(plan.parameters)))
            store.db.executemany(
                f"INSERT INTO runs ({cols}) VALUES ({marks})",
                ([r.run_id, r.scenario, r.controller, json.dumps(r.values),
                  *(_cell(r.values[p]) for p in plan.parameters)] for r in plan.runs))
        return store

    @classmethod
    def open(cls, folder: Path) -> Store:
        path = Path(folder) / DB_NAME
        if not path.is_file():
            raise StoreError(f"{folder}: not a campaign folder (no {DB_NAME} in it)")
        store = cls(path)
        try:
            store.meta("name")
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{path}: not a campaign database ({exc})") from None
        return store

    def close(self) -> None:
        self.db.close()

    def meta(self, key: str) -> str:
        row = self.db.execute("SELECT value FROM campaign WHERE key = ?", (key,)).fetchone()
        if row is None:
            raise StoreError(f"{self.path}: campaign table has no {key!r}")
        return row[0]

    def meta_json(self, key: str) -> Any:
        return json.loads(self.meta(key))

    # -- the work ------------------------------------------------------------------------------------
    def todo(self) -> list[Run]:
        """The runs without a result: pending ones and those whose task failed."""
        rows = self.db.execute("SELECT run_id, scenario, controller, values_json FROM runs "
                               "WHERE status != 'done' ORDER BY run_id").fetchall()
        return [Run(r["run_id"], r["scenario"], r["controller"], json.loads(r["values_json"])) for r in rows]

    def record(self, run_id: str, result: dict[str, Any]) -> bool:
        """Write one run's result; False (and nothing written) if the run had its result already."""
        cols = [c for c in RESULT_COLUMNS if c in result]
        sets = ", ".join(f"{_q(c)} = ?" for c in cols)
        with self.db:
            cur = self.db.execute(
                f"UPDATE runs SET {sets}, status = 'done', error = NULL, finished = ? "
                f"WHERE run_id = ? AND status != 'done'",
                [_cell(result[c]) for c in cols] + [_now(), run_id])
        return cur.rowcount == 1

    def record_error(self, run_id: str, message: str) -> bool:
        with self.db:
            cur = self.db.execute("UPDATE runs SET status = 'error', error = ?, finished = ? "
                                  "WHERE run_id = ? AND status != 'done'", (message, _now(), run_id))
        return cur.rowcount == 1

    def counts(self) -> dict[str, int]:
        out = {"pending": 0, "done": 0, "error": 0}
        for status, n in self.db.execute("SELECT status, COUNT(*) FROM runs GROUP BY status"):
            out[status] = n
        out["stopped"] = self.db.execute("SELECT COUNT(*) FROM runs WHERE status = 'done' AND ok = 0"
                                         ).fetchone()[0]
        return out

    def rows(self, where: str = "status = 'done'") -> list[dict[str, Any]]:
        return [dict(r) for r in self.db.execute(f"SELECT * FROM runs WHERE {where} ORDER BY run_id")]

    def columns(self) -> list[str]:
        return [r[1] for r in self.db.execute("PRAGMA table_info(runs)")]

    def export_csv(self, path: Path) -> Path:
        cols = [c for c in self.columns() if c != "values_json"]
        with path.open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for row in self._iter(cols):
                w.writerow(row)
        return path

    def _iter(self, cols: list[str]) -> Iterator[tuple]:
        yield from self.db.execute(f"SELECT {', '.join(_q(c) for c in cols)} FROM runs ORDER BY run_id")


def _now() -> str:
    return _dt.datetime.now().astimezone().isoformat(timespec="milliseconds")

"""The recording of a calibration session: raw ADC counts per step, so the fit can be redone offline.

A CSV with a commented header. The header names the plan and each step's wrench, so a recording cannot
be fitted against a plan it was not made with; the rows are raw counts and the node's saturation flags
(bit j set: channel F(j+1) flagged), the data before any scaling, which stays a config matter.

    # rig calibrate recording v1
    # plan: uarm-basic
    # step 0: 0 0 0 0 0 0
    # step 1: 4.903325 0 0 0 0 -0.196133
    step,c1,c2,c3,c4,c5,c6,saturated
    0,12,-3,...,0

Step 0 is the tare. A session appends a step only once the operator accepts it, flushed at once, so an
interrupted session leaves a readable (if incomplete) file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from firmware_protocol.catalogue import CATALOGUE
from rig.yamlfile import shorten

from .errors import RecordingError
from .plan import LoadPlan

MAGIC = "# rig calibrate recording v1"
MAX_BYTES = 64 << 20  # a session of 10^6 samples is ~40 MB
_CODE = CATALOGUE.spec("DAQ_A").signal(CATALOGUE.numbered(("DAQ_A",), "ch")[0][0])
CODE_MIN, CODE_MAX = _CODE.raw_min, _CODE.raw_max  # what the DAQ frame can carry
FLAGS_MAX = (1 << 6) - 1  # one bit per channel
STEP_MAX = 100_000
COLUMNS = "step,c1,c2,c3,c4,c5,c6,saturated"
WRENCH_RTOL = 1e-6  # header wrenches are written with 9 significant figures


@dataclass(frozen=True)
class StepData:
    counts: np.ndarray  # (m, 6) int
    saturated: np.ndarray  # (m, 6) bool


@dataclass(frozen=True)
class Recording:
    plan: str
    wrenches: dict[int, np.ndarray]  # step -> (6,) as recorded in the header
    steps: dict[int, StepData]
    source: str


def _wrench_text(w: np.ndarray) -> str:
    return " ".join(f"{v:.9g}" for v in w)


class RecordingWriter:
    """Writes the header at once and one block per accepted step."""

    def __init__(self, path: str | Path, plan: LoadPlan) -> None:
        self.path = Path(path)
        self._fh: TextIO = self.path.open("w", encoding="utf-8", newline="\n")
        lines = [MAGIC, f"# plan: {plan.name}", f"# step 0: {_wrench_text(np.zeros(6))}"]
        lines += [f"# step {s.number}: {_wrench_text(s.wrench)}" for s in plan.steps]
        self._fh.write("\n".join(lines + [COLUMNS]) + "\n")
        self._fh.flush()

    def step(self, number: int, data: StepData) -> None:
        bits = (np.asarray(data.saturated, dtype=np.int64) << np.arange(6)).sum(axis=1)
        rows = [f"{number}," + ",".join(str(int(c)) for c in row) + f",{int(b)}"
                for row, b in zip(data.counts, bits, strict=True)]
        self._fh.write("\n".join(rows) + "\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_recording(path: str | Path) -> Recording:
    p = Path(path)
    try:
        with p.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise RecordingError(f"cannot read recording {p}: {exc.strerror or exc}") from None
    if len(raw) > MAX_BYTES:
        raise RecordingError(f"{p}: larger than {MAX_BYTES >> 20} MiB: not a calibration recording")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{p}: not a calibration recording (not UTF-8 at byte {exc.start})") from None
    lines = text.splitlines()
    if not lines or lines[0].strip() != MAGIC:
        raise RecordingError(f"{p}: line 1: not a calibration recording (expected {MAGIC!r})")
    plan, wrenches, rows, blocks = None, {}, {}, {}
    header_done = False
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        if not header_done:
            if line.startswith("# plan:"):
                plan = line.split(":", 1)[1].strip()
            elif line.startswith("# step "):
                head, _, values = line[2:].partition(":")
                try:
                    number = int(head.split()[1])
                    wrenches[number] = np.array([float(v) for v in values.split()])
                except (ValueError, IndexError):
                    raise RecordingError(f"{p}: line {lineno}: bad step header {shorten(line)}") from None
                if len(wrenches[number]) != 6 or not np.isfinite(wrenches[number]).all():
                    raise RecordingError(f"{p}: line {lineno}: step {number} header needs 6 finite numbers")
            elif line.strip() == COLUMNS:
                header_done = True
            elif not line.startswith("#"):
                raise RecordingError(f"{p}: line {lineno}: expected the column line {COLUMNS!r}")
            continue
        fields = line.split(",")
        try:
            values = [int(v) for v in fields]
        except ValueError:
            raise RecordingError(f"{p}: line {lineno}: expected 8 integers, got {shorten(line)}") from None
        if len(values) != 8:
            raise RecordingError(f"{p}: line {lineno}: expected 8 integer fields, got {shorten(line)}")
        _check_row(p, lineno, values)
        rows.setdefault(values[0], []).append(values[1:])
    if plan is None or not header_done:
        raise RecordingError(f"{p}: the header lacks '# plan:' or the column line")
    for number, block in rows.items():
        a = np.array(block, dtype=np.int64)
        blocks[number] = StepData(a[:, :6], ((a[:, 6:7] >> np.arange(6)) & 1).astype(bool))
    return Recording(plan, wrenches, blocks, str(p))


def _check_row(p: Path, lineno: int, values: list[int]) -> None:
    """A row within what the wire can carry: a code out of the ADC's range is a damaged file, not noise."""
    if not 0 <= values[0] <= STEP_MAX:
        raise RecordingError(f"{p}: line {lineno}: step {values[0]} is not a step number (0..{STEP_MAX})")
    for j, code in enumerate(values[1:7], start=1):
        if not CODE_MIN <= code <= CODE_MAX:
            raise RecordingError(f"{p}: line {lineno}: c{j} = {code} is outside the ADC's code range "
                                 f"[{CODE_MIN}, {CODE_MAX}]")
    if not 0 <= values[7] <= FLAGS_MAX:
        raise RecordingError(f"{p}: line {lineno}: saturated = {values[7]} is not six flag bits "
                             f"(0..{FLAGS_MAX})")


def check_against(rec: Recording, plan: LoadPlan) -> None:
    """Refuse a recording that was not made with this plan, naming the first step that differs."""
    if rec.plan != plan.name:
        raise RecordingError(f"{rec.source}: recorded for plan {rec.plan!r}, not {plan.name!r} "
                             f"({plan.source})")
    expected = {0: np.zeros(6)} | {s.number: s.wrench for s in plan.steps}
    for number in sorted(set(expected) | set(rec.wrenches) | set(rec.steps)):
        if number not in expected:
            raise RecordingError(f"{rec.source}: step {number} is not in the plan, which has steps 1.."
                                 f"{len(plan.steps)} (and the tare, step 0)")
        if number not in rec.wrenches:
            raise RecordingError(f"{rec.source}: step {number}: not in the recording's header")
        w, want = rec.wrenches[number], expected[number]
        if not np.allclose(w, want, rtol=WRENCH_RTOL, atol=1e-9):
            raise RecordingError(f"{rec.source}: step {number}: recorded under the load "
                                 f"[{_wrench_text(w)}] but the plan asks [{_wrench_text(want)}]")
        if number not in rec.steps:
            raise RecordingError(f"{rec.source}: step {number}: no samples recorded "
                                 "(an interrupted session?)")

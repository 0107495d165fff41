"""The measuring half of `rig calibrate`: tare, then each step of the plan, asking the operator as it goes.

Nothing here knows about buses: `read()` returns one sample (counts (6,), saturated flags (6,)) per rig
cycle, or None for a cycle without a fresh DAQ sample; `prompt(text, step)` asks the operator and returns
the answer (an injectable function, so a test or the simulated fixture can be the operator). Every wait is
bounded in rig cycles (settle_timeout_s at the rig's rate), so it means the same on the rig and in lockstep.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rig.config.sensor import SensorConfig

from .analysis import counts_to_forces, tare_figures
from .errors import CalibrateError, NotSteady
from .plan import LoadPlan, Step
from .recording import RecordingWriter, StepData
from .steady import Steadiness, steadiness

Reader = Callable[[], "tuple[np.ndarray, np.ndarray] | None"]
Prompt = Callable[[str, Step], str]
Progress = Callable[[int, int], None]

TARE = Step(0, np.zeros(6), False, "remove every load from the sensor")


class Aborted(CalibrateError):
    """The operator quit (q, or end of input); the recording holds the steps accepted so far."""


def stdin_prompt(text: str, step: Step) -> str:
    """The interactive operator: the terminal. End of input counts as quitting."""
    try:
        return input(text + " ")
    except EOFError:
        return "q"


class Session:
    def __init__(self, plan: LoadPlan, sensor: SensorConfig, read: Reader, prompt: Prompt, rate_hz: float,
                 progress: Callable[[str], Progress] | None = None) -> None:
        self.plan, self.sensor, self.read, self.prompt = plan, sensor, read, prompt
        self.timeout_cycles = int(np.ceil(plan.capture.settle_timeout_s * rate_hz))
        self.progress = progress
        self.last_unsteady: Steadiness | None = None

    def _ask(self, text: str, step: Step) -> str:
        answer = self.prompt(text, step).strip().lower()
        if answer == "q":
            raise Aborted(f"{step.name}: calibration aborted by the operator (q or end of input)")
        return answer

    def _settle(self, step: Step) -> bool:
        """Read until the last steady_window samples are steady; False after the timeout."""
        c = self.plan.capture
        window: deque[np.ndarray] = deque(maxlen=c.steady_window)
        for _ in range(self.timeout_cycles):
            sample = self.read()
            if sample is None:
                continue
            window.append(counts_to_forces(self.sensor, np.asarray(sample[0])[None, :])[0])
            if len(window) == c.steady_window and steadiness(np.array(window), c.steady_threshold).ok:
                return True
        self.last_unsteady = steadiness(np.array(window), c.steady_threshold) if len(window) >= 4 else None
        return False

    def _capture(self, step: Step, m: int) -> StepData:
        bar = self.progress(f"step {step.number}") if self.progress else None
        counts, flags = [], []
        for _ in range(m + self.timeout_cycles):
            sample = self.read()
            if sample is not None:
                counts.append(np.asarray(sample[0], dtype=np.int64))
                flags.append(np.asarray(sample[1], dtype=bool))
                if bar:
                    bar(len(counts), m)
                if len(counts) == m:
                    return StepData(np.array(counts), np.array(flags))
        raise CalibrateError(f"{step.name}: only {len(counts)} of {m} DAQ samples arrived within "
                             f"{m + self.timeout_cycles} cycles; is the DAQ node sending?")

    def _measure(self, step: Step, m: int) -> StepData:
        """Prompt, settle, capture, and let the operator redo the step until it is accepted."""
        text = "remove every load, press Enter" if step.number == 0 else \
            f"step {step.number}/{len(self.plan.steps)}: {step.text}, press Enter (q quits)"
        while True:
            self._ask(text, step)
            if not self._settle(step):
                why = self.last_unsteady.worst() if self.last_unsteady else "no DAQ samples"
                s = self.plan.capture.settle_timeout_s
                if self._ask(f"{step.name}: not steady after {s:g} s ({why}); r retries, "
                             "Enter aborts", step) != "r":
                    raise NotSteady(f"{step.name}: not steady within {s:g} s: {why}")
                continue
            data = self._capture(step, m)
            f = counts_to_forces(self.sensor, data.counts)
            moved = steadiness(f, self.plan.capture.steady_threshold)
            note = "" if moved.ok else f" -- it moved while captured ({moved.worst()})"
            mean = " ".join(f"{x:+.3f}" for x in f.mean(axis=0))
            if self._ask(f"{step.name}: mean F = [{mean}] N{note}; Enter accepts, r redoes", step) != "r":
                return data

    def run(self, recording: str | Path) -> Path:
        """Measure the tare and every step, appending each accepted one to the recording file."""
        c = self.plan.capture
        with RecordingWriter(recording, self.plan) as out:
            tare = self._measure(TARE, c.tare_samples)
            tare_figures(self.sensor, tare, c.steady_threshold)  # refuses an unsteady tare
            out.step(0, tare)
            for step in self.plan.steps:
                out.step(step.number, self._measure(step, c.samples))
        return Path(recording)

"""The campaign's progress line: runs (or a tune's trials) done of all, failed (a task error or a stopped
run), and how many a minute, in the unit it counts."""

from __future__ import annotations

import sys
import time
from typing import Any


class CampaignProgress:
    """A rich progress bar on a terminal; on anything else one plain line every `every` runs."""

    def __init__(self, total: int, done: int = 0, failed: int = 0, *, label: str = "runs",
                 enabled: bool = True, every: int = 10) -> None:
        self.total, self.done, self.failed = total, done, failed
        self.label = label
        self._start_done = done
        self._t0 = time.monotonic()
        self._every = every
        self._bar: Any = None
        self._task: Any = None
        self._enabled = enabled
        if enabled and sys.stderr.isatty():
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("failed {task.fields[failed]}"),
                                 TextColumn(f"{{task.fields[rate]:.1f}} {label}/min"), TimeRemainingColumn(),
                                 transient=False)
            self._task = self._bar.add_task(label, total=total, completed=done, failed=failed, rate=0.0)
            self._bar.start()

    @property
    def rate_per_min(self) -> float:
        elapsed = time.monotonic() - self._t0
        return 60.0 * (self.done - self._start_done) / elapsed if elapsed > 0 else 0.0

    def update(self, *, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, failed=self.failed, rate=self.rate_per_min)
        elif self._enabled and (self.done % self._every == 0 or self.done == self.total):
            print(f"{self.label}: {self.done}/{self.total} done, {self.failed} failed, "
                  f"{self.rate_per_min:.1f} {self.label}/min", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

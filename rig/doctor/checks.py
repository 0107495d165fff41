"""One verdict of `rig doctor`: what was checked, what was found, and how to fix it."""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass


class Verdict(enum.StrEnum):
    OK = "ok"
    WARN = "warn"  # works, with a cost the line names; the host still counts as ready
    FAIL = "fail"  # the 1 kHz loop will not hold (or not start) until it is fixed
    SKIP = "skip"  # the check cannot apply here; the line says why


@dataclass(frozen=True)
class Check:
    name: str
    verdict: Verdict
    found: str
    fix: str = ""

    def line(self) -> str:
        fix = f"; fix: {self.fix}" if self.fix and self.verdict in (Verdict.WARN, Verdict.FAIL) else ""
        return f"{self.verdict.upper():<4} {self.name}: {self.found}{fix}"

    def as_dict(self) -> dict[str, str]:
        return {k: str(v) for k, v in asdict(self).items()}


def ready(checks: list[Check]) -> bool:
    """The host is ready when no check failed (warnings and skips do not stop it)."""
    return not any(c.verdict == Verdict.FAIL for c in checks)

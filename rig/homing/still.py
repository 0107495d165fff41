"""Is the arm still? The encoder counts of every joint steady over a window of the rig's own time."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from rig.errors import RigError


class NotStill(RigError):
    """The counts did not stay steady for the window before the timeout."""


def wait_still(read: Callable[[], tuple[float, np.ndarray | None]], names: list[str], window_s: float,
               spread: int, timeout_s: float) -> np.ndarray:
    """Read (t, counts) until every joint's counts stayed within `spread` for `window_s` of the rig's time;
    the last counts. A cycle without every count (None: a frame missed it) is skipped. NotStill names the
    joint that moved most, and by how much, after `timeout_s`."""
    seen: deque[tuple[float, np.ndarray]] = deque()
    t0: float | None = None
    start: float | None = None
    worst = np.zeros(len(names), dtype=np.int64)
    while True:
        t, got = read()
        start = t if start is None else start
        if got is None:
            if t - start > timeout_s:
                raise NotStill(f"no complete encoder reading within {timeout_s:g} s: check the drives' "
                               "ENC_STATE frames (rig monitor --bus)")
            continue
        counts = np.asarray(got, dtype=np.int64)
        t0 = t if t0 is None else t0
        seen.append((t, counts))
        while seen and t - seen[0][0] > window_s:
            seen.popleft()
        block = np.array([c for _, c in seen])
        moved = block.max(axis=0) - block.min(axis=0)
        worst = np.maximum(worst, moved)
        if t - t0 >= window_s and (moved <= spread).all():
            return counts
        if t - t0 > timeout_s:
            i = int(np.argmax(worst))
            raise NotStill(f"the arm is not still: {names[i]} moved by {int(worst[i])} counts within "
                           f"{window_s:g} s (steady is at most {spread}) for {timeout_s:g} s; hold it still "
                           "and home again")

"""The cycle-start lateness histogram of metrics.json (`late_us_histogram`), from the record's column.

Bins, in µs, log-spaced at four a decade (each edge 1.78x the one before) from 1 µs up to 100 cycle
periods, with the frame window (timing.deadline_fraction of the period) and the period itself as edges:
- below 1 µs is one bin: a lockstep run is all zeros, and a wall-clock cycle that spins to its start
  begins within a few hundred ns of it, under what time.monotonic's call itself costs;
- four a decade tell 50 from 100 µs (the p99 goal) and 1 from 2 ms, in 23 bins for a 1 kHz run;
- the window is an edge because a cycle that begins later than it is an overrun (rig.clock.WallClock):
  the counts from that edge up are the run's overruns; the period is an edge because a cycle later than
  it took its whole slot;
- 100 periods (100 ms at 1 kHz) is where a stock kernel's worst wake-ups lie without SCHED_FIFO; later
  than that is the last, open bin.
"""

from __future__ import annotations

import math

import numpy as np

PER_DECADE = 4
FLOOR_US = 1.0
TOP_PERIODS = 100


def edges_us(period_s: float, deadline_fraction: float) -> list[float]:
    """The bins' lower edges from the second bin on (the first holds everything below FLOOR_US)."""
    period_us = period_s * 1e6
    top = TOP_PERIODS * period_us
    steps = math.ceil(PER_DECADE * math.log10(top / FLOOR_US))
    grid = {round(FLOOR_US * 10 ** (k / PER_DECADE), 3) for k in range(steps + 1)}
    grid |= {round(period_us, 3), round(deadline_fraction * period_us, 3)}
    return sorted(grid)  # the last grid edge is the first at or above the top


def histogram(late_us: np.ndarray, period_s: float, deadline_fraction: float) -> dict:
    """{"edges_us": e, "counts": c, ...}: c[0] cycles began less than e[0] late, c[i] in [e[i-1], e[i]),
    c[-1] at e[-1] or later; so len(c) == len(e) + 1 and sum(c) is the cycles with a finite lateness."""
    edges = edges_us(period_s, deadline_fraction)
    late = np.asarray(late_us, dtype=float)
    late = late[np.isfinite(late)]
    at = np.searchsorted(np.asarray(edges), late, side="right")  # edges[i-1] <= x < edges[i] -> i
    counts = np.bincount(at, minlength=len(edges) + 1)
    return {"edges_us": edges, "counts": [int(c) for c in counts],
            "period_us": period_s * 1e6, "window_us": deadline_fraction * period_s * 1e6}

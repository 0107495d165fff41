"""The machine figure every bench prints beside its own: `python -m timeit "sum(range(1000))"`, in µs.

This shared 2-core VM's speed moves by up to 1.8x from one minute to the next with nothing of ours
running; the figure says which state a bench's numbers were taken in. The goal benches print it before
and after (`around`), so a change of state in the middle of a run shows.
"""

from __future__ import annotations

import os
import timeit
from collections.abc import Callable, Iterator
from contextlib import contextmanager


def figure_us(number: int = 2000, repeat: int = 5) -> float:
    """The best of `repeat` loops of `number` runs of sum(range(1000)), µs a run (as `python -m timeit`)."""
    return min(timeit.repeat("sum(range(1000))", number=number, repeat=repeat)) / number * 1e6


def line() -> str:
    """The figure and the load average, for a bench's header."""
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"timeit sum(range(1000)) {figure_us():.1f} µs; load average {load}; {os.cpu_count()} cores"


@contextmanager
def around(say: Callable[[str], None] = print) -> Iterator[None]:
    """The figure before and after the block."""
    say(f"machine before: {line()}")
    try:
        yield
    finally:
        say(f"machine after:  {line()}")

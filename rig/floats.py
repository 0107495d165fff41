"""One vector as Python floats, for the per-cycle code.

The cycle's vectors are 3 or 6 long, where one numpy call costs more than comparing and summing Python
floats; and they come as numpy arrays (a RigState's) or as tuples of floats (the compiled kernel's
`update_values`). numpy scalars would turn the float arithmetic back into numpy's, so sequences are
converted entry by entry.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def floats(x: np.ndarray | Sequence[float]) -> list[float]:
    """A vector (numpy array or sequence of numbers) as a list of Python floats."""
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]

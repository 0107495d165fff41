"""How long `rig identify`'s computation takes on 20 s of excitation at 1 kHz (the issue's budget: 10 s).

    .venv/bin/python bench/identify.py [--repeats R]

The record is made from the model (tests/identify/synthetic.py: exact q, τ of the default plant with
white noise), written into nothing: what is timed is rig.identify.pipeline.identify_recordings (derivatives,
the regressor, the weighted fit, physical consistency), the wall clock, median of R runs. Reading a run
folder's samples.bin adds ~0.1 s, the report PNG ~2 s (matplotlib's import).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rig.identify.excitation import Excitation  # noqa: E402
from rig.identify.pipeline import Options, identify_recordings  # noqa: E402
from rig.loading import load_config  # noqa: E402
from tests.identify.synthetic import EXCITATION, recording  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cfg = load_config()
    exc = Excitation(EXCITATION.q0, 10.0, EXCITATION.a * 0.6, EXCITATION.b * 0.6)
    rec = recording(cfg, periods=2, noise_std=(0.005, 0.005, 0.003), exc=exc)  # 2 x 10 s at 1 kHz
    plain = dataclasses.replace(rec, excitation=None)
    for name, data, options in (("periodic (excitation)", rec, Options()),
                                ("periodic, ratios off", rec, Options(ratios=False)),
                                ("filtered (any run)", plain, Options())):
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            identify_recordings([data], options)
            times.append(time.perf_counter() - start)
        print(f"{name:<24} median {statistics.median(times):.3f} s over {args.repeats} "
              f"({rec.t.size} samples; load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()

"""metrics.json's numbers: the median and percentiles without numpy.ma are numpy's, bit for bit."""

import subprocess
import sys

import numpy as np
import pytest

from rig.experiment.metrics import median, percentile


@pytest.mark.parametrize("n", [1, 2, 3, 4, 4001, 4000])
def test_median_is_numpys_to_the_bit(n):
    rng = np.random.default_rng(n)
    for a in (rng.normal(size=n) * 1e3, rng.integers(0, 5, size=n).astype(float), rng.exponential(size=n)):
        assert median(a) == float(np.median(a)) or (np.isnan(median(a)) and np.isnan(np.median(a)))
        assert np.float64(median(a)).tobytes() == np.float64(np.median(a)).tobytes()


@pytest.mark.parametrize("n", [1, 2, 3, 7, 100, 101, 4000, 4001])
@pytest.mark.parametrize("p", [0, 1, 50, 90, 99, 99.9, 100])
def test_percentile_is_numpys_to_the_bit(n, p):
    rng = np.random.default_rng(n)
    for a in (rng.normal(size=n) * 1e3, rng.integers(0, 5, size=n) * 1.0, rng.exponential(size=n) * 1e-6):
        mine, numpys = np.float64(percentile(a, p)), np.float64(np.percentile(a, p))
        assert mine.tobytes() == numpys.tobytes(), (n, p, mine, numpys)


def test_median_and_percentile_of_nothing_or_a_nan_are_nan():
    for f in (median, lambda a: percentile(a, 90)):
        assert np.isnan(f(np.array([])))
        assert np.isnan(f(np.array([1.0, np.nan, 2.0])))


def test_the_metrics_do_not_import_numpy_ma():
    code = ("import sys, numpy as np\nfrom rig.experiment.metrics import median, percentile\n"
            "median(np.arange(5.0)), percentile(np.arange(5.0), 99)\nprint('numpy.ma' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "False"

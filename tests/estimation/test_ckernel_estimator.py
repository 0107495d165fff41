"""The compiled Savitzky-Golay estimator (rig._ckernel) against the Python reference, sample for sample.

Why 1e-12 rad/s. Both take the same weights (the compiled one is handed the reference's rows, and off
the grid it asks polyfit.fit_weights for them) and the same rest decisions (the same comparisons of the
same doubles), so they differ only in the order of the sum v = Σ_i w_i q_i over the 30-sample window:
numpy's matmul goes to BLAS, which sums in SIMD blocks, C in index order. Each of the ~30 additions
rounds by at most half an ulp of its partial sum; the partial sums stay below Σ_i |w_i| · max|q|
= 382 s⁻¹ × 1.5 rad ≈ 570 rad/s on the Section 7 path, half an ulp of which is 5.7e-14 rad/s. The
roundings have random signs, so each sum is within a few × √30 × 5.7e-14 ≈ 3e-13 of the exact one, and
two of them within 1e-12 of each other (seen: ~1e-13). The acceleration row's weights are larger by
Σ|a_row| / Σ|v_row|, and so is its bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_protocol import cores
from rig.estimation import EstimationError, SavitzkyGolay, TrackingObserver, make_estimator
from rig.estimation.compiled import CompiledSavitzkyGolay
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.reference import JointReference

TOL = 1e-12  # rad/s, see the module docstring
RESOLUTION = 2 * math.pi / 98304  # the default encoder: 4096 counts x gear 24

pytestmark = pytest.mark.skipif(
    not cores.built("host"), reason="rig._ckernel is not built (no C compiler at install): only Python runs"
)


def _savgol(**section):
    cfg = load_config()
    est = cfg.estimation.model_copy(update={"method": "savgol",
                                            "savgol": cfg.estimation.savgol.model_copy(update=section)})
    return cfg.model_copy(update={"estimation": est})


def section7_samples(rng: np.random.Generator, *, irregular: bool) -> tuple[np.ndarray, np.ndarray]:
    """Times and encoder angles of the Section 7 reference, at rest before and after, with tracking
    noise, quantised to counts; with `irregular`, late, early and missed cycles as a loaded host has."""
    cfg = load_config()
    con = LineConstraint.from_config(cfg)
    ref = JointReference.from_config(cfg, con)
    steps = np.full(4600, 1e-3)
    if irregular:
        steps[rng.choice(4600, 40, replace=False)] = 2e-3  # a missed cycle
        late = rng.choice(4600, 60, replace=False)
        steps[late] = 1.4e-3  # a late sample ...
        steps[np.minimum(late + 1, 4599)] = 0.6e-3  # ... and the next one on time
    t = -0.2 + np.concatenate(([0.0], np.cumsum(steps)))
    q = np.array([ref(float(s))[0] for s in t])
    q += rng.normal(0.0, 2e-5, q.shape) * ((t > 0) & (t < 4))[:, None]  # no noise while at rest
    phase = rng.uniform(0, RESOLUTION, 3)
    return t, np.floor((q + phase) / RESOLUTION) * RESOLUTION - phase


def run_both(cfg, t, q):
    py, c = make_estimator(cfg, core="python"), make_estimator(cfg, core="compiled")
    assert type(py) is SavitzkyGolay and isinstance(c, CompiledSavitzkyGolay)
    worst_v = worst_a = 0.0
    rest = 0
    for e in (py, c):
        e.reset(q[0], float(t[0]))
    for k in range(1, t.size):
        a, b = py.update(q[k], float(t[k])), c.update(q[k], float(t[k]))
        # The compiled zeros are the rest logic's (a sum is rarely exactly 0): the reference's too.
        assert np.all(a[b == 0.0] == 0.0), (t[k], a, b)
        rest += int(np.count_nonzero(b == 0.0))
        worst_v = max(worst_v, float(np.abs(a - b).max()))
        if py.acceleration is not None:
            worst_a = max(worst_a, float(np.abs(py.acceleration - c.acceleration).max()))
        else:
            assert c.acceleration is None
    assert py.t == c.t
    return worst_v, worst_a, rest, py


@pytest.mark.parametrize("irregular", [False, True], ids=["lockstep", "late-and-missed"])
@pytest.mark.parametrize(("window_s", "polyorder"), [(0.030, 2), (0.040, 3), (0.020, 1)])
def test_compiled_savgol_equals_the_reference_along_section7(window_s, polyorder, irregular):
    t, q = section7_samples(np.random.default_rng(7), irregular=irregular)
    worst_v, worst_a, rest, py = run_both(_savgol(window_s=window_s, polyorder=polyorder), t, q)
    assert worst_v <= TOL
    if polyorder >= 2:
        ratio = np.abs(py._a_row).sum() / np.abs(py._v_row).sum()
        assert worst_a <= TOL * ratio
    assert rest > 100  # the runs start and end at rest: the rest logic is exercised


def test_the_first_update_without_reset_initialises_and_returns_a_copy():
    c = make_estimator(_savgol(), core="compiled")
    assert c.t is None and c.velocity.tolist() == [0.0, 0.0, 0.0]
    v = c.update(np.array([0.1, 0.2, 0.3]), 1.0)
    assert v.tolist() == [0.0, 0.0, 0.0] and v is not c.velocity and c.t == 1.0
    v2 = c.update([0.1, 0.2, 0.3], 1.001)  # a list is a sample too
    assert v2 is c.velocity


@pytest.mark.parametrize(
    "sample",
    [
        ("update", (np.array([0.0, np.nan, 0.0]), 1.001)),
        ("update", (np.zeros(2), 1.001)),
        ("update", (np.zeros((1, 3)), 1.001)),
        ("update", (np.zeros(3), 1.0)),  # not after the previous sample
        ("update", (np.zeros(3), 1.5)),  # a gap beyond max_gap
        ("update", (np.zeros(3), float("inf"))),
        ("update", (np.zeros(3), "soon")),
        ("reset", (np.zeros(3), 2.0, np.array([0.0, 0.0, np.inf]))),
    ],
    ids=["nan", "shape", "2-d", "time", "gap", "inf-time", "str-time", "reset-dq"],
)
def test_compiled_savgol_fails_with_the_reference_message(sample):
    method, args = sample
    messages = []
    for core in ("python", "compiled"):
        est = make_estimator(_savgol(), core=core)
        est.reset(np.zeros(3), 1.0)
        with pytest.raises(EstimationError) as info:
            getattr(est, method)(*args)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_other_methods_fall_back_to_python():
    cfg = load_config()
    tracking = cfg.model_copy(update={"estimation": cfg.estimation.model_copy(update={"method": "tracking"})})
    assert isinstance(make_estimator(tracking), TrackingObserver)
    with pytest.raises(ValueError, match="savgol and observer only"):
        make_estimator(tracking, core="compiled")

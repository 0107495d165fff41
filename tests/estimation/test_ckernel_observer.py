"""The compiled model observer (rig._ckernel.Observer) against the Python ModelObserver, sample for sample.

Why 1e-12 rad/s. The observer's arithmetic is Python floats throughout (lists and `math`, no numpy): the
C evaluates every expression of observer.py, tracking.py's gains and rule.py's eq. (6) in the same order,
compiled with -ffp-contract=off (no fused multiply-adds), calling the same C library's cos, sin, sqrt, exp
and pow that `math` and `**` call in this process, and makes the same rest decisions on the same doubles.
So the two are equal bit for bit (seen: 0.0). The tolerance is what one stray rounding per cycle
anywhere (a libm a half-ulp off, say) could cost: a half-ulp of the innovation r (|q| < 1.6 rad, so
< 1.8e-16 rad) enters q̂ with gain g_q = 0.31, q̂̇ with k_v = g_v/dt = 39 s⁻¹ and d with k_a = g_a/dt² =
1650 s⁻² (20 Hz at 1 kHz); the loop's poles sit at exp(−2π·20·1e-3) = 0.88, so such errors, of random
sign, pile up over its memory of ~1/(1 − 0.88)³ ≈ 600 samples to ~√600 ≈ 25 times one: velocity within
25 × 39 × 1.8e-16 ≈ 2e-13 rad/s, under 1e-12. The acceleration takes the innovation with k_a instead of
k_v, so its bound is TOL × k_a / k_v.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_protocol import cores
from rig.config import RigConfig
from rig.control import make_controller
from rig.devices.encoder import EncoderScale
from rig.estimation import EstimationError, ModelObserver, make_estimator
from rig.estimation.compiled import CompiledModelObserver
from rig.estimation.factory import rule_model
from rig.experiment.runner import run_experiment
from rig.loading import load_config
from rig.model.constraint import ConstraintError
from rig.runlog import RunFolder, read_samples
from sim_backend.plant import ConstrainedPlant

TOL = 1e-12  # rad/s, see the module docstring

pytestmark = pytest.mark.skipif(
    not cores.built("host"), reason="rig._ckernel is not built (no C compiler at install): only Python runs"
)


@pytest.fixture(scope="module")
def cfg() -> RigConfig:
    cfg = load_config()
    assert cfg.estimation.method == "observer"  # the default: what these tests are about
    return cfg


def closed_loop(cfg: RigConfig, steps: np.ndarray) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(t, q, τ held) of a Section 7 closed loop as the host's estimator sees it: FS1 on the simulated
    plant (disturbance on), encoder counts for q, the Python observer's q̇ fed back, the command clamped
    to the torque limits and held over each interval of `steps` (s)."""
    plant = ConstrainedPlant(cfg, disturbance=True)
    ctrl = make_controller(cfg, "fs1")
    est = make_estimator(cfg, core="python")
    scales = [EncoderScale.from_config(j.encoder) for j in cfg.joints]
    limits = np.array(cfg.safety.torque_limits)
    held = np.zeros(cfg.n_joints)
    samples = []
    dt_prev = cfg.timing.period
    for k, dt in enumerate(steps):
        s = plant.state
        q = np.array([e.to_angle(e.to_counts(float(x))) for e, x in zip(scales, s.q, strict=True)])
        if k == 0:
            est.reset(q, s.t)
            dq = np.zeros(cfg.n_joints)
        else:
            dq = est.update(q, s.t, held)
        samples.append((s.t, q, held.copy()))
        held = np.clip(ctrl.update(s.t, q, dq, s.wrench, dt_prev).tau, -limits, limits)
        plant.step(held, float(dt))
        dt_prev = float(dt)
    return samples


def section7_steps(rng: np.random.Generator | None, n: int = 4200) -> np.ndarray:
    """Sample intervals: the 1 ms grid, or (rng) with late, early and missed cycles as a loaded host has."""
    steps = np.full(n, 1e-3)
    if rng is not None:
        steps[rng.choice(n, 40, replace=False)] = 2e-3  # a missed cycle
        late = rng.choice(n, 60, replace=False)
        steps[late] = 1.4e-3  # a late sample ...
        steps[np.minimum(late + 1, n - 1)] = 0.6e-3  # ... and the next one early
    return steps


@pytest.mark.parametrize("irregular", [False, True], ids=["lockstep", "late-and-missed"])
def test_compiled_observer_equals_the_reference_along_a_section7_loop(cfg, irregular):
    samples = closed_loop(cfg, section7_steps(np.random.default_rng(11) if irregular else None))
    py, c = make_estimator(cfg, core="python"), make_estimator(cfg, core="compiled")
    assert type(py) is ModelObserver and isinstance(c, CompiledModelObserver)
    t0, q0, _ = samples[0]
    py.reset(q0, t0)
    c.reset(q0, t0)
    worst_v = worst_a = 0.0
    rest = off_grid = 0
    for k, (t, q, tau) in enumerate(samples[1:], start=1):
        a, b = py.update(q, t, tau), c.update(q, t, tau)
        assert np.all(a[b == 0.0] == 0.0), (t, a, b)  # the zeros are the rest logic's, in both
        rest += int(np.count_nonzero(b == 0.0))
        off_grid += abs((t - samples[k - 1][0]) - py.period) > 1e-9 * py.period
        worst_v = max(worst_v, float(np.abs(a - b).max()))
        worst_a = max(worst_a, float(np.abs(py.acceleration - c.acceleration).max()))
    assert py.t == c.t
    gq, gv, ga = py._nominal_gains
    assert worst_v <= TOL
    assert worst_a <= TOL * (ga / py.period**2) / (gv / py.period)
    assert rest > 100  # the run starts and ends at rest: the rest logic is exercised
    assert (off_grid > 150) == irregular  # late and missed samples take the gains for their own dt
    assert float(np.abs(np.array([s[2] for s in samples])).max()) > 0.1  # the model sees real torques


def test_without_torque_the_compiled_observer_is_the_model_free_one_too(cfg):
    """tau=None (and tau left out) is the model-free step in both, mixed with torque steps."""
    samples = closed_loop(cfg, section7_steps(None, 800))
    py, c = make_estimator(cfg, core="python"), make_estimator(cfg, core="compiled")
    for e in (py, c):
        e.reset(samples[0][1], samples[0][0], dq=np.array([0.01, -0.01, 0.0]))
    for k, (t, q, tau) in enumerate(samples[1:]):
        args = (q, t) if k % 3 == 0 else (q, t, None) if k % 3 == 1 else (q, t, tau)
        assert np.abs(py.update(*args) - c.update(*args)).max() <= TOL
    c2 = make_estimator(cfg, core="compiled")
    c2.update(q=samples[0][1], t=samples[0][0])
    assert c2.update(q=samples[1][1], t=samples[1][0], tau=samples[1][2]).shape == (3,)  # keywords


def test_the_first_update_without_reset_initialises_and_returns_a_copy(cfg):
    c = make_estimator(cfg, core="compiled")
    assert c.t is None and c.velocity.tolist() == [0.0, 0.0, 0.0] and c.uses_torque
    v = c.update(np.array([0.1, 0.2, 0.3]), 1.0, np.ones(3))
    assert v.tolist() == [0.0, 0.0, 0.0] and v is not c.velocity and c.t == 1.0
    v2 = c.update([0.1, 0.2, 0.3], 1.001, [0.0, 0.0, 0.0])  # lists are samples too
    assert v2 is c.velocity and c.acceleration.shape == (3,)


@pytest.mark.parametrize(
    "sample",
    [
        ("update", (np.array([0.0, np.nan, 0.0]), 1.001)),
        ("update", (np.zeros(2), 1.001)),
        ("update", (np.zeros((1, 3)), 1.001)),
        ("update", (np.zeros(3), 1.001, np.zeros(2))),
        ("update", (np.zeros(3), 1.001, np.array([0.0, np.inf, 0.0]))),
        ("update", (np.zeros(3), 1.0)),  # not after the previous sample
        ("update", (np.zeros(3), 1.5)),  # a gap beyond max_gap
        ("update", (np.zeros(3), float("inf"))),
        ("update", (np.zeros(3), "soon")),
        ("reset", (np.zeros(3), 2.0, np.array([0.0, 0.0, np.inf]))),
    ],
    ids=["nan", "shape", "2-d", "tau-shape", "tau-inf", "time", "gap", "inf-time", "str-time", "reset-dq"],
)
def test_compiled_observer_fails_with_the_reference_message(cfg, sample):
    method, args = sample
    messages = []
    for core in ("python", "compiled"):
        est = make_estimator(cfg, core=core)
        est.reset(np.zeros(3), 1.0)
        with pytest.raises(EstimationError) as info:
            getattr(est, method)(*args)
        messages.append(str(info.value))
        assert est.t == 1.0  # a rejected sample leaves the state as it was
    assert messages[0] == messages[1]


def test_a_model_state_off_the_rule_fails_with_the_constraints_message(cfg):
    """The model's q1 beyond the rule's reach: the constraint's ConstraintError, from both, state kept."""
    messages = []
    for core in ("python", "compiled"):
        est = make_estimator(cfg, core=core)
        est.reset(np.array([3.0, 0.0, 0.0]), 0.0)
        with pytest.raises(ConstraintError) as info:
            est.update(np.array([3.0, 0.0, 0.0]), 1e-3, np.zeros(3))
        messages.append(str(info.value))
        assert est.t == 0.0
        est.update(np.array([3.0, 0.0, 0.0]), 1e-3)  # without the torque the model is not asked
    assert messages[0] == messages[1]


def test_only_the_rules_model_runs_compiled(cfg):
    """The default and an explicit rule_model compile; the caller's own model, or UARM_PURE_PYTHON, or
    core="python" runs the Python reference; core="compiled" with a model it cannot run is an error."""
    assert isinstance(make_estimator(cfg), CompiledModelObserver)
    assert isinstance(make_estimator(cfg, model=rule_model(cfg)), CompiledModelObserver)
    est = make_estimator(cfg)
    assert isinstance(est, ModelObserver) and est.bandwidth_hz == 20.0  # what the other tests read
    assert est.model.dynamics.arm.masses.tolist() == [lk.mass for lk in cfg.arm.links]

    def custom(q, dq, tau):
        return [0.0, 0.0, 0.0]

    assert type(make_estimator(cfg, model=custom)) is ModelObserver
    assert type(make_estimator(cfg, core="python")) is ModelObserver
    with pytest.raises(ValueError, match="the compiled kernel runs the rule's eq. \\(6\\)"):
        make_estimator(cfg, model=custom, core="compiled")


def test_the_registry_forces_the_python_observer(cfg):
    with cores.forcing("python", "host"):
        assert type(make_estimator(cfg)) is ModelObserver
    with cores.forcing("compiled", "host"):
        assert isinstance(make_estimator(cfg), CompiledModelObserver)
        assert "observer" in cores.automatic("host")


def test_a_whole_run_with_the_compiled_observer_equals_the_forced_fallback(cfg, tmp_path, monkeypatch):
    """run_experiment end to end with the default (observer) estimator and NOM, whose compiled law is
    bit for bit the reference's (tests/control/test_ckernel.py): so a difference here would be the
    observer's. The samples of the compiled run are those of UARM_PURE_PYTHON=1 within 1e-12 (the
    encoder's counts and the torque frames' integers absorb such differences, so the plants see the same)."""
    runs = {}
    for core in ("compiled", "python"):
        expected = CompiledModelObserver if core == "compiled" else ModelObserver
        with cores.forcing(core, "host"):
            assert type(make_estimator(cfg)) is expected
            result = run_experiment(cfg, controller="nom", out=tmp_path / core, exact_out=True)
        assert result.stop.ok, result.stop
        runs[core] = read_samples(result.folder / RunFolder.SAMPLES)
    a, b = runs["compiled"], runs["python"]
    assert a.keys() == b.keys() and len(a["t"]) == len(b["t"]) == 4001
    for column in a:
        if column == "compute_us":  # CPU time, not a result
            continue
        both_nan = np.isnan(a[column]) & np.isnan(b[column])
        diff = np.where(both_nan, 0.0, np.abs(a[column] - b[column]))
        assert math.isfinite(diff.max()) and diff.max() <= TOL, (column, diff.max())

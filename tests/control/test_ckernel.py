"""The compiled controller (rig._ckernel) against the Python reference law, fed the same inputs.

Why 1e-12, and where the two may differ at all. The C evaluates every expression of law.py, rule.py,
constraint.py and reference.py in the same order, compiled with -ffp-contract=off (no fused
multiply-adds), and calls the same C library's cos, sin, atan2, sqrt and remainder that `math` calls in
this process: so qd, q̇d, x1, x2, λ and λc are equal bit for bit, and so is all of NOM's τ. The adaptive
four differ in two places only:
- the sums ΞΘ = Θ ξ (27 or 7 terms per joint), ΘᵀR⁻¹Θ and ‖Θ‖² (up to 81 terms): numpy hands them to
  BLAS, which sums in SIMD blocks, C in index order. Reordering a sum of p terms changes it by at most
  p·ε·Σ|terms|; with ‖Θ‖ ≤ M_θ = 5 and |ξ_j| ≤ 1, Σ|Θ_kj ξ_j| ≤ √27·5 < 26, so ΞΘ (and τ) moves by
  < 27 × 1.1e-16 × 26 ≈ 8e-14, and ‖Θ‖ (≤ 5) by < 81 × 1.1e-16 × 5 ≈ 4.5e-14;
- tanh (NN1, NN2): numpy evaluates its own vectorised tanh, within an ulp or two of the C library's:
  2 × 1.1e-16 × Σ|Θ_kj| < 2.2e-16 × 14 ≈ 3e-15 in τ.
Θ's increments are elementwise products of identical numbers, so these per-cycle differences do not
accumulate beyond the rounding of each cycle; 1e-12 is ten times the worst case above.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_protocol import cores
from rig.config import RigConfig
from rig.control import ControlError, Controller, make_controller
from rig.control.compiled import CompiledController
from rig.devices.encoder import EncoderScale
from rig.estimation import make_estimator
from rig.experiment.runner import run_experiment
from rig.model.constraint import ConstraintError
from rig.runlog import RunFolder, read_samples
from sim_backend.plant import ConstrainedPlant

NAMES = ("nom", "nn1", "nn2", "fs1", "fs2")
TOL = 1e-12  # see the module docstring
EXACT = ("qd", "dqd", "x1", "x2", "lam", "lambda_c", "projected")  # the same operations in the same order
CLOSE = ("tau", "theta_norm", "estimate")  # a reordered BLAS sum or numpy's tanh inside

needs_kernel = pytest.mark.skipif(
    not cores.built("host"), reason="rig._ckernel is not built (no C compiler at install): only Python runs"
)


def _with_control(cfg: RigConfig, **update) -> RigConfig:
    return cfg.model_copy(update={"control": cfg.control.model_copy(update=update)})


def record_inputs(cfg: RigConfig, name: str, duration: float) -> list[tuple]:
    """(t, q, q̇, wrench, dt) of a Section 7 closed loop as the host sees it: the reference controller
    on the simulated plant, encoder counts for q, the configured estimator's q̇, the sensor's wrench."""
    plant = ConstrainedPlant(cfg, disturbance=True)
    ctrl = make_controller(cfg, name, core="python")
    est = make_estimator(cfg, core="python")
    scales = [EncoderScale.from_config(j.encoder) for j in cfg.joints]
    dt = cfg.timing.period
    inputs = []
    for k in range(int(round(duration / dt)) + 1):
        s = plant.state
        q = np.array([e.to_angle(e.to_counts(float(x))) for e, x in zip(scales, s.q, strict=True)])
        if k == 0:
            est.reset(q, s.t)
            dq = np.zeros(cfg.n_joints)
        else:
            dq = est.update(q, s.t)
        inputs.append((s.t, q, dq.copy(), s.wrench.copy(), dt))
        plant.step(ctrl.update(s.t, q, dq, s.wrench, dt).tau, dt)
    return inputs


def compare(cfg: RigConfig, name: str, inputs: list[tuple]) -> dict[str, float]:
    """Both implementations over the same inputs; the largest difference per output field."""
    py = make_controller(cfg, name, core="python")
    c = make_controller(cfg, name, core="compiled")
    assert isinstance(py, Controller) and isinstance(c, CompiledController)
    worst = dict.fromkeys(EXACT + CLOSE, 0.0)
    projected = 0
    for t, q, dq, wrench, dt in inputs:
        a, b = py.update(t, q, dq, wrench, dt), c.update(t, q, dq, wrench, dt)
        for field in EXACT:
            if np.any(np.asarray(getattr(a, field)) != np.asarray(getattr(b, field))):
                raise AssertionError(f"{name} at t = {t}: {field} {getattr(a, field)} != {getattr(b, field)}")
        for field in CLOSE:
            d = float(np.max(np.abs(np.asarray(getattr(a, field)) - np.asarray(getattr(b, field)))))
            worst[field] = max(worst[field], d)
        projected += bool(a.projected)
    worst["cycles_projected"] = projected
    return worst


@pytest.fixture(scope="module")
def section7_inputs(cfg) -> dict[str, list[tuple]]:
    return {name: record_inputs(cfg, name, cfg.task.trajectory.duration) for name in NAMES}


@needs_kernel
@pytest.mark.parametrize("name", NAMES)
def test_compiled_law_equals_the_reference_over_a_section7_run(cfg, section7_inputs, name):
    worst = compare(cfg, name, section7_inputs[name])
    for field in CLOSE:
        assert worst[field] <= TOL, (field, worst[field])
    if name == "nom":  # no BLAS sum and no tanh: bit for bit
        assert worst["tau"] == 0.0


@needs_kernel
@pytest.mark.parametrize("name", ("nn1", "nn2", "fs1", "fs2"))
def test_every_option_of_the_law_compiled_alike(cfg, name):
    """A boundary layer, a small Θ ball (‖Θ‖ reaches 0.002 within ~0.3 s here: projection and clamp at
    work), unequal rates, gravity, a force reference, another k_vsc: the options the law reads, 1.5 s."""
    options = _with_control(cfg, boundary_layer=0.004, m_theta=0.002, rho=(0.5, 0.75, 1.25), k_vsc=0.005,
                            k_lambda=(3.0, 1.5))
    options = options.model_copy(update={
        "arm": options.arm.model_copy(update={"gravity": (0.0, -0.5)}),
        "task": options.task.model_copy(update={"force_reference": (0.4, 0.01)}),
    })
    worst = compare(options, name, record_inputs(options, name, 1.5))
    assert worst["cycles_projected"] > 100  # eq. (13)'s second branch is exercised, not skipped
    for field in CLOSE:
        assert worst[field] <= TOL, (field, worst[field])


@needs_kernel
def test_compiled_law_takes_lists_and_keywords_and_keeps_outputs_fresh(cfg):
    c = make_controller(cfg, "fs1", core="compiled")
    py = make_controller(cfg, "fs1", core="python")
    q, dq, _ = c.reference(1.0)
    wrench = [0.2, 0, 0, 0, 0, 0.01]
    args = {"t": 1.0, "q": (q + 1e-3).tolist(), "dq": dq.tolist(), "wrench": wrench, "dt": 1e-3}
    a, b = c.update(**args), py.update(**args)
    assert a.tau.tolist() == pytest.approx(b.tau.tolist(), abs=TOL) and type(a) is type(b)
    second = c.update(**{**args, "t": 1.001})
    assert second.tau is not a.tau and second.qd is not a.qd  # arrays are fresh per cycle
    assert c.theta.shape == (3, 27) and c.theta_norm == second.theta_norm > 0


@needs_kernel
@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("q", np.array([np.nan, 0.0, 0.0]), ControlError),
        ("dq", [0.0, np.inf, 0.0], ControlError),
        ("wrench", np.zeros(3), ControlError),
        ("q", np.zeros((1, 3)), ControlError),
        ("dt", 0.0, ControlError),
        ("dt", float("nan"), ControlError),
        ("q", np.array([3.0, 0.0, 0.0]), ConstraintError),  # q1 beyond the rule's reach
        ("dq", np.array([1e308, 0.0, 0.0]), ControlError),  # finite input, non-finite torque
    ],
)
@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning", "ignore:invalid value:RuntimeWarning")
def test_compiled_law_fails_with_the_reference_message(cfg, field, value, error):
    q, dq, _ = make_controller(cfg, "nom", core="python").reference(0.5)
    args = {"t": 0.5, "q": q, "dq": dq, "wrench": np.zeros(6), "dt": 1e-3, field: value}
    messages = []
    for core in ("python", "compiled"):
        with pytest.raises(error) as info:
            make_controller(cfg, "fs1", core=core).update(**args)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_the_registry_forces_the_python_reference(cfg):
    """Forced to Python: the automatic choice is the fallback, and the registry says why."""
    with cores.forcing("python", "host"):
        assert cores.automatic("host") == "python (asked for)" or not cores.built("host")
        ctrl = make_controller(cfg, "fs1")
        assert isinstance(ctrl, Controller) and ctrl.core == "python"
    expected = CompiledController if cores.choose("host") is not None else Controller
    assert isinstance(make_controller(cfg, "fs1"), expected)
    with pytest.raises(ValueError, match="core must be"):
        make_controller(cfg, "fs1", core="fast")


@needs_kernel
def test_a_whole_run_compiled_equals_the_forced_fallback(cfg, tmp_path, monkeypatch):
    """run_experiment end to end (bus, HAL, estimator, supervisor, controller, simulated rig): the samples
    of the compiled run are those of the Python run within 1e-12 (the bound above; the encoder's counts
    and the torque frames' integers absorb such differences, so the plants see the same commands)."""
    runs = {}
    for core in ("compiled", "python"):
        with cores.forcing(core, "host"):
            result = run_experiment(cfg, controller="fs1", out=tmp_path / core, exact_out=True)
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

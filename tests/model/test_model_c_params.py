"""The public constants the compiled twins are built from (c_params): what the Python computes with.

The parity tests (tests/sim/test_csim.py, tests/control, tests/estimation) hold the C equal to the Python
frame by frame; these hold the declared parameters to the objects' own arithmetic, bit for bit.
"""

import math

import pytest

from rig.loading import load_config
from rig.model.constraint import MIN_COS_U, LineConstraint
from rig.model.disturbance import Disturbance
from rig.model.dynamics import PlanarArm
from rig.model.rule import RuleDynamics

CFG = load_config()


def _dynamics(gravity: tuple[float, float]) -> RuleDynamics:
    links = CFG.arm.links
    arm = PlanarArm([lk.mass for lk in links], [lk.inertia for lk in links], [lk.length for lk in links],
                    [lk.com for lk in links], gravity)
    return RuleDynamics(arm, LineConstraint.from_config(CFG))


@pytest.mark.parametrize("gravity", [(0.0, 0.0), (0.3, -9.81)])
def test_the_rule_constants_are_the_kernels_own(gravity):
    dyn = _dynamics(gravity)
    p = dyn.c_params()
    assert p["gravity"] == (1.0 if gravity != (0.0, 0.0) else 0.0) and (p["gx"], p["gy"]) == gravity
    assert p["masses_moments"] == tuple(dyn.arm.w.tolist()) and p["min_cos_u"] == MIN_COS_U
    assert p["h11"] == dyn.arm.W[0, 0] + dyn.arm.inertias[0] and p["w13"] == dyn.arm.W[0, 2]
    assert p["branch"] == dyn.constraint.branch and p["c"] == dyn.constraint.c
    # θ = ψ + u by rotation: (cos ψ, sin ψ) of ψ = atan β, to the last bits of the one sqrt
    assert math.isclose(p["cpsi"], math.cos(math.atan(p["beta"])), rel_tol=4e-16)
    assert math.isclose(p["spsi"], math.sin(math.atan(p["beta"])), rel_tol=4e-16)
    # sigma_terms' s at q1 from the declared constants alone, in its order of operations: the same bits
    q1 = 0.3
    s = (p["l1"] * (p["beta"] * math.cos(q1) - math.sin(q1)) + p["b_wrist"]) / (p["l2"] * p["k"])
    assert s == dyn.constraint.sigma_terms(q1)[2]


def test_the_disturbance_constants_give_its_values():
    d = Disturbance.from_config(CFG, enabled=True)
    p = d.c_params()
    t = 2.1  # after the onset
    env = math.exp(-(t - p["centre"]) * (t - p["centre"]) * p["inv_2mu2"])
    want = tuple(a * env * math.sin(w * t) for a, w in zip(p["amplitudes"], p["omegas"], strict=True))
    assert p["enabled"] and t > p["onset"] and d.values(t) == want
    assert Disturbance.from_config(CFG, enabled=False).c_params()["enabled"] is False

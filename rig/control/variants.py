"""The five controllers of Section 7 as configurations of the one law of eq. (14).

Case names follow Remark 2 and the conclusions (Section 7.1.1 contradicts itself): NN1/FS1 are Case 1,
F0 + ΞΘ with ΞΘ estimating ΔF; NN2/FS2 are Case 2, ΞΘ replacing all of F; NOM is eq. (14) without ΞΘ.
"""

from __future__ import annotations

from rig import kernel
from rig.config import RigConfig
from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.reference import JointReference

from .adaptation import AdaptiveLaw
from .approximators import make_approximator
from .compiled import CompiledController
from .law import Controller, Gains

# name -> (approximator or None, include_nominal F0)
VARIANTS: dict[str, tuple[str | None, bool]] = {
    "nom": (None, True),
    "nn1": ("neural", True),
    "nn2": ("neural", False),
    "fs1": ("fuzzy", True),
    "fs2": ("fuzzy", False),
}


def make_controller(
    cfg: RigConfig, name: str | None = None, *, core: str = "auto"
) -> Controller | CompiledController:
    """The controller `name` (default cfg.control.controller) with the nominal model of cfg.arm.

    core (rig.kernel.module): "auto" runs the compiled kernel when it is built (all five controllers,
    every option), else the Python law; "python" or "compiled" asks for one.
    """
    c = cfg.control
    key = (name if name is not None else c.controller).lower()
    if key not in VARIANTS:
        raise ValueError(f"unknown controller {key!r}: expected one of {', '.join(VARIANTS)}")
    kind, include_nominal = VARIANTS[key]
    arm = PlanarArm.from_config(cfg)  # the nominal model (Table 2), never the simulated plant
    constraint = LineConstraint.from_config(cfg)
    reference = JointReference.from_config(cfg, constraint)
    gains = Gains(p=c.p, k0=c.k0, k_vsc=c.k_vsc, boundary_layer=c.boundary_layer, k_lambda=c.k_lambda)
    approximator = adaptive = None
    if kind is not None:
        approximator = make_approximator(kind, c.neural, c.fuzzy)
        adaptive = AdaptiveLaw(c.rho, approximator.n_features, c.m_theta)
    law = Controller(
        key.upper(), arm, constraint, reference, gains, cfg.task.force_reference,
        approximator, adaptive, include_nominal,
    )
    ckernel = kernel.module(core)
    return CompiledController(law, ckernel) if ckernel is not None else law

"""The controller of eq. (14) and the adaptive law of eq. (13); defaults are Table 3's.

Table 3 prints p, k0, k_lambda and rho as 3x3 diagonals. With n - m = 1 reduced coordinate only one
entry of p and k0 acts (x1, x2 are scalars and E picks joint 1); k_lambda acts on the m = 2 constraint
forces; rho is read as one adaptation rate per joint block of Theta, used as a divisor (eq. 13's rho^-1).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from rig.names import CONTROLLERS

from .base import Section

ControllerName = Literal[CONTROLLERS]  # type: ignore[valid-type]  # the one list, in rig.names
Rate = Annotated[float, Field(gt=0)]  # eq. (13) divides by it
Gain = Annotated[float, Field(ge=0)]  # a negative force gain is positive feedback


class NeuralConfig(Section):
    """Section 7.1.1: 7 tanh neurons per joint on xe = [q1, dq1, qd1, dqd1, ddqd1]."""

    biases: tuple[float, ...] = (-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0)
    input_weights: tuple[float, float, float, float, float] = (1.0, 1.0, -1.0, -1.0, -1.0)


class FuzzyConfig(Section):
    """Section 7.1.2 and Fig. 13: 3 sets on the position error, 3 on the velocity error, 9 rules."""

    position_universe_deg: float = Field(0.01, gt=0, description="± range of Fig. 13 (left), degrees")
    velocity_universe_deg_s: float = Field(0.2, gt=0, description="± range of Fig. 13 (right), deg/s")


class ControlConfig(Section):
    controller: ControllerName = "fs1"
    p: float = Field(2.5, gt=0, description="1/s, eq. (7)")
    k0: float = Field(0.35, gt=0, description="N·m·s/rad, eq. (10)")
    k_lambda: tuple[Gain, Gain] = Field((2.0, 2.0), description="eq. (11), per constraint force")
    rho: tuple[Rate, ...] = Field((0.75, 0.75, 0.75), description="eq. (13), one rate per joint block")
    k_vsc: float = Field(
        0.003, ge=0, description="N·m, k(xe) of eq. (14), constant: not given by the paper (a few mN·m)"
    )
    boundary_layer: float = Field(
        0.0, ge=0, description="rad/s; 0 keeps sgn() of eq. (14), > 0 replaces it by sat(s / width)"
    )
    m_theta: float = Field(
        5.0, gt=0, description="bound on the Euclidean ||Theta|| of eq. (13): not given by the paper; the"
        " default experiment peaks near 0.2 (Case 2), so 5 guards against drift without binding"
    )
    neural: NeuralConfig = NeuralConfig()
    fuzzy: FuzzyConfig = FuzzyConfig()

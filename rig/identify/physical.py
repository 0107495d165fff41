"""Physical consistency: a real arm (masses > 0, inertias about the centres of mass > 0, each centre of mass
on its link) whose base parameters are the identified ones, or the nearest such base parameters.

In the plane a link's inertia tensor reduces to its mass and I_zz about the centre of mass, so the
pseudo-inertia's positive definiteness (Rucker & Wensing 2022's log-Cholesky factor, planar) is m > 0 and
I > 0. From the base parameters (rig.identify.regressor), outermost link first, with r_k chosen:

    m_n = MX_n / r_n,  m_k = (MX_k − l_k Σ_{i>k} m_i) / r_k,  I_k = ZZ_k − m_k r_k² − l_k² Σ_{i>k} m_i,

and link 1's mass is free in a horizontal plane (it only enters ZZ_1 with r_1): the nominal one is kept
where it fits. `reconstruct` tries the nominal centres of mass first (the config's plant factors then
describe the arm: rig twin needs that), then searches the centres of mass. If no arm reproduces π̂,
`project` finds the physical arm whose base parameters are nearest in the covariance's metric
((π − π̂)ᵀ Σ⁻¹ (π − π̂)), over log m, logit(r/l) and log I, which cannot leave the physical set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize

from rig.model.dynamics import PlanarArm

from .regressor import BaseSet

TINY = 1e-9  # of the nominal value: a mass or inertia below this is not a real link


@dataclass(frozen=True)
class PhysicalArm:
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray

    def arm(self, lengths: np.ndarray, gravity: np.ndarray) -> PlanarArm:
        return PlanarArm(self.masses, self.inertias, lengths, self.coms, gravity)


def from_coms(base: BaseSet, pi: np.ndarray, coms: np.ndarray, m1: float) -> PhysicalArm:
    """The arm with these centres of mass (and link 1's mass when gravity leaves it free) for π's inertia."""
    n, l = base.n, base.lengths
    zz = pi[:n]
    links = (int(name[2:]) - 1 for name in base.inertial_names[n:])
    mx = dict(zip(links, pi[n:base.n_inertial], strict=True))
    m = np.zeros(n)
    inertia = np.zeros(n)
    beyond = 0.0  # Σ_{i>k} m_i
    for k in range(n - 1, -1, -1):
        if k in mx:
            m[k] = (mx[k] - l[k] * beyond) / coms[k]
        else:  # link 1 in a horizontal plane
            m[k] = m1
        inertia[k] = zz[k] - m[k] * coms[k] ** 2 - l[k] ** 2 * beyond
        beyond += m[k]
    return PhysicalArm(m, np.asarray(coms, dtype=float).copy(), inertia)


def _feasible(arm: PhysicalArm, nominal: PlanarArm) -> bool:
    return bool(np.all(arm.masses > TINY * nominal.masses) and np.all(arm.inertias > TINY * nominal.inertias))


def _distance(arm: PhysicalArm, nominal: PlanarArm) -> float:
    """How far from the nominal arm, in log ratios (a scale-free distance)."""
    parts = [arm.masses / nominal.masses, arm.inertias / nominal.inertias,
             np.maximum(arm.coms, 1e-12) / np.maximum(nominal.coms, 1e-12)]
    return float(sum(np.sum(np.log(np.abs(p)) ** 2) for p in parts))


def reconstruct(base: BaseSet, pi: np.ndarray, nominal: PlanarArm) -> PhysicalArm | None:
    """A physical arm with base parameters π (its inertial part), nearest the nominal one; None if none."""
    l = base.lengths
    m1_free = not base.has_gravity

    def arm_of(z: np.ndarray) -> PhysicalArm:
        coms = l / (1.0 + np.exp(-z[: base.n]))
        return from_coms(base, pi, coms, float(np.exp(z[-1])) if m1_free else 0.0)

    first = from_coms(base, pi, nominal.coms, float(nominal.masses[0]))
    if _feasible(first, nominal):
        return first
    # Search: logit(r/l) per link and log m1; first the most feasible point, then the nearest to nominal.
    start = np.concatenate([np.log(nominal.coms / (l - nominal.coms)), [np.log(nominal.masses[0])]])

    def worst(z: np.ndarray) -> float:
        a = arm_of(z)
        return -float(min(np.min(a.masses / nominal.masses), np.min(a.inertias / nominal.inertias)))

    best = minimize(worst, start, method="Nelder-Mead",
                    options={"maxiter": 4000, "xatol": 1e-8, "fatol": 1e-10})
    if not _feasible(arm_of(best.x), nominal):
        return None

    def cost(z: np.ndarray) -> float:
        a = arm_of(z)
        return _distance(a, nominal) if _feasible(a, nominal) else 1e12

    near = minimize(cost, best.x, method="Nelder-Mead", options={"maxiter": 4000})
    return arm_of(near.x) if _feasible(arm_of(near.x), nominal) else arm_of(best.x)


def project(base: BaseSet, pi: np.ndarray, cov: np.ndarray, nominal: PlanarArm) -> PhysicalArm:
    """The physical arm whose inertial base parameters are nearest π̂ in the covariance's metric."""
    k, n, l = base.n_inertial, base.n, base.lengths
    block = cov[:k, :k]
    chol = np.linalg.cholesky(np.linalg.inv(block + 1e-30 * np.eye(k)))

    def physical(z: np.ndarray) -> PhysicalArm:
        return PhysicalArm(np.exp(z[:n]), l / (1.0 + np.exp(-z[n:2 * n])), np.exp(z[2 * n:]))

    def residual(z: np.ndarray) -> np.ndarray:
        a = physical(z)
        return chol.T @ (base.parameters(a.arm(l, base.gravity))[:k] - pi[:k])

    z0 = np.concatenate([np.log(nominal.masses), np.log(nominal.coms / (l - nominal.coms)),
                         np.log(nominal.inertias)])
    # fewer residuals than unknowns in a horizontal plane (5 for 9): trf, not lm
    fit = least_squares(residual, z0, method="trf", max_nfev=20000, xtol=1e-14, ftol=1e-14)
    return physical(fit.x)


@dataclass(frozen=True)
class Consistent:
    arm: PhysicalArm
    parameters: np.ndarray  # (p,) the base parameters of that arm and the friction kept ≥ 0
    moved: np.ndarray  # (p,) (consistent − identified) / σ
    projected: bool  # no physical arm reproduced the estimate: it was moved to the nearest one


def make_consistent(base: BaseSet, pi: np.ndarray, cov: np.ndarray, nominal: PlanarArm) -> Consistent:
    p = base.size
    pi = np.asarray(pi[:p], dtype=float)
    std = np.sqrt(np.diag(cov)[:p])
    arm = reconstruct(base, pi, nominal)
    projected = arm is None
    if arm is None:
        arm = project(base, pi, cov[:p, :p], nominal)
    out = pi.copy()
    out[: base.n_inertial] = base.parameters(arm.arm(base.lengths, base.gravity))[: base.n_inertial]
    out[base.n_inertial:] = np.maximum(pi[base.n_inertial:], 0.0)  # friction dissipates
    moved = (out - pi) / np.where(std > 0, std, np.inf)
    return Consistent(arm, out, moved, projected)

"""Velocity estimators on quantised encoder angles: RMS and max error and lag against the true derivative.

Run: .venv/bin/python bench/velocity.py [--config PATH] [--sweep]

Motions (4 s, every joint):
- section7: the experiment of Section 7 as the simulated rig moves it. The true plant
  (sim_backend.plant: the arm of cfg.plant on the rule, friction, torque-constant error, the disturbance
  τd inside) is driven by the configured controller (cfg.control.controller, Table 3's gains, tracking the
  rig.model reference) fed the plant's TRUE q, q̇, so the motion is the same whatever estimator is tested.
  Torques are held over each control period; the plant is stepped at 20 kHz to give a fine truth.
- chirp: q = A(t)(1 − cos φ(t)), f = φ'/2π sweeping 0.2 → 10 Hz, A = V/φ' so the speed amplitude is
  V = 0.2 rad/s throughout; its derivative is analytic. At 10 Hz that asks 12.6 rad/s², about the most a
  2 N·m drive gives link 3 (M33 ≈ 0.17 kg·m²): a stress test, faster than anything the arm does in Section 7.
Samples are taken from the 20 kHz truth at 1 kHz and 500 Hz and quantised by the encoder's own conversion
(rig.devices.encoder, the count below) with a random sub-count phase per joint.
Lag = the delay τ minimising RMS(v̂(t) − v(t − τ)) over the whole run (truth interpolated on the grid).
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from dataclasses import dataclass

import numpy as np

from rig.config import RigConfig
from rig.config.estimation import EstimationConfig, TrackingConfig
from rig.control import make_controller
from rig.devices.encoder import EncoderScale
from rig.estimation import make_estimator
from rig.loading import load_config
from sim_backend.plant import ConstrainedPlant

FINE_HZ = 20_000
COARSE_COUNTS = 2000
RATES = (1000.0, 500.0)
LAGS = np.arange(-5e-3, 40e-3 + 1e-12, 0.1e-3)


@dataclass(frozen=True)
class Motion:
    name: str
    t: np.ndarray  # (N,) fine grid, s
    q: np.ndarray  # (N, n) rad
    dq: np.ndarray  # (N, n) rad/s


def section7_motion(cfg: RigConfig) -> Motion:
    """The closed loop of Section 7 on the true state: what the rig's joints do, sampled at FINE_HZ."""
    per = FINE_HZ / cfg.timing.rate_hz
    if abs(per - round(per)) > 1e-9:
        raise SystemExit(
            f"timing.rate_hz = {cfg.timing.rate_hz:g} does not divide the {FINE_HZ} Hz truth grid"
        )
    per = round(per)
    plant = ConstrainedPlant(cfg)
    ctrl = make_controller(cfg)
    steps = round(cfg.task.trajectory.duration * cfg.timing.rate_hz)
    q = np.empty((steps * per + 1, cfg.n_joints))
    dq = np.empty_like(q)
    i = 0
    for _ in range(steps):
        s = plant.state
        tau = ctrl.update(s.t, s.q, s.dq, s.wrench, cfg.timing.period).tau
        for _ in range(per):
            q[i], dq[i] = s.q, s.dq
            i += 1
            plant.step(tau, 1.0 / FINE_HZ)
            s = plant.state
    q[i], dq[i] = s.q, s.dq
    return Motion("section7", np.arange(q.shape[0]) / FINE_HZ, q, dq)


def chirp_motion(n: int, duration: float, f0: float = 0.2, f1: float = 10.0, speed: float = 0.2) -> Motion:
    t = np.arange(round(duration * FINE_HZ) + 1) / FINE_HZ
    k = (f1 - f0) / duration
    phase = 2.0 * math.pi * (f0 * t + 0.5 * k * t * t)
    w = 2.0 * math.pi * (f0 + k * t)
    amp = speed / w
    damp = -speed * 2.0 * math.pi * k / (w * w)
    q = amp * (1.0 - np.cos(phase))
    dq = damp * (1.0 - np.cos(phase)) + speed * np.sin(phase)
    return Motion("chirp", t, np.repeat(q[:, None], n, 1), np.repeat(dq[:, None], n, 1))


def quantise(q: np.ndarray, rad_per_count: float, rng: np.random.Generator) -> np.ndarray:
    """What the host reads: the encoder's floor-of-counts conversion, each joint at a random phase."""
    out = np.empty_like(q)
    for j in range(q.shape[1]):
        scale = EncoderScale(rad_per_count, 1, float(rng.uniform(0.0, rad_per_count)))
        out[:, j] = [scale.to_angle(scale.to_counts(float(v))) for v in q[:, j]]
    return out


def run(est_cfg: EstimationConfig, t: np.ndarray, qm: np.ndarray, rate: float, res: float) -> np.ndarray:
    est = make_estimator(est_cfg, qm.shape[1], rate, res)
    v = np.empty_like(qm)
    est.reset(qm[0], float(t[0]))
    v[0] = est.velocity
    for i in range(1, t.size):
        v[i] = est.update(qm[i], float(t[i]))
    return v


def lag_of(v: np.ndarray, t: np.ndarray, motion: Motion) -> float:
    """τ (s) best aligning v(t) with the truth at t − τ; a parabola through the best grid point refines it."""
    costs = np.empty(LAGS.size)
    for i, tau in enumerate(LAGS):
        truth = np.column_stack([np.interp(t - tau, motion.t, motion.dq[:, j]) for j in range(v.shape[1])])
        costs[i] = np.mean((v - truth) ** 2)
    i = int(np.argmin(costs))
    if 0 < i < LAGS.size - 1:
        c0, c1, c2 = costs[i - 1 : i + 2]
        den = c0 - 2.0 * c1 + c2
        if den > 0:
            return float(LAGS[i] + 0.5 * (c0 - c2) / den * (LAGS[1] - LAGS[0]))
    return float(LAGS[i])


@dataclass(frozen=True)
class Score:
    rms: float
    max: float
    lag: float


def score(est_cfg: EstimationConfig, motion: Motion, rate: float, res: float, seed: int) -> Score:
    step = round(FINE_HZ / rate)
    t, q, dq = motion.t[::step], motion.q[::step], motion.dq[::step]
    qm = quantise(q, res, np.random.default_rng(seed))
    v = run(est_cfg, t, qm, rate, res)
    err = v - dq
    return Score(float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err))), lag_of(v, t, motion))


ODRIVE_BANDWIDTH_HZ = 1000.0 / (2.0 * math.pi)  # ODrive's encoder PLL: 1000 rad/s, kp = 2 bw, ki = bw²


def candidates(base: EstimationConfig) -> list[tuple[str, EstimationConfig]]:
    """Every method with the config's settings, plus ODrive's order-2 PLL at its default bandwidth."""
    rows = []
    for method in ("backward", "butterworth", "savgol", "tracking", "levant"):
        rows.append((_label(base, method), base.model_copy(update={"method": method})))
    pll = base.tracking.model_copy(update={"order": 2, "bandwidth_hz": ODRIVE_BANDWIDTH_HZ})
    rows.append(
        (
            _label(base, "tracking", pll) + " ODrive",
            base.model_copy(update={"method": "tracking", "tracking": pll}),
        )
    )
    return rows


def _label(c: EstimationConfig, method: str, tracking: TrackingConfig | None = None) -> str:
    if method == "butterworth":
        return f"butterworth {c.butterworth.order}/{c.butterworth.cutoff_hz:g}Hz"
    if method == "savgol":
        return f"savgol {c.savgol.window_s * 1e3:g}ms p={c.savgol.polyorder}"
    if method == "tracking":
        k = tracking or c.tracking
        return f"tracking o{k.order}/{k.bandwidth_hz:.3g}Hz"
    if method == "levant":
        return f"levant L={c.levant.lipschitz:g}"
    return method


def sweep_settings(base: EstimationConfig) -> list[tuple[str, EstimationConfig]]:
    rows: list[tuple[str, EstimationConfig]] = []

    def add(method: str, **upd: object) -> None:
        sub = getattr(base, method).model_copy(update=upd)
        c = base.model_copy(update={"method": method, method: sub})
        rows.append((_label(c, method), c))

    for order, fc in ((2, 75.0), (2, 100.0), (2, 150.0), (2, 200.0), (4, 100.0), (4, 150.0)):
        add("butterworth", order=order, cutoff_hz=fc)
    for p, windows in (
        (1, (0.005, 0.010)),
        (2, (0.015, 0.020, 0.025, 0.030, 0.040)),
        (3, (0.030, 0.040, 0.050)),
    ):
        for w in windows:
            add("savgol", window_s=w, polyorder=p)
    for order, bws in ((2, (50.0, 100.0, 150.0)), (3, (25.0, 30.0, 35.0, 40.0, 50.0, 60.0))):
        for bw in bws:
            add("tracking", order=order, bandwidth_hz=bw)
    for lip in (1.0, 5.0, 20.0, 50.0):
        add("levant", lipschitz=lip)
    return rows


def admissible(sec7: Score, chirp: Score, bd_chirp: Score) -> bool:
    """The selection rule: lag <= 2 ms on both motions, chirp RMS no worse than the backward difference's."""
    return abs(sec7.lag) <= 2e-3 and abs(chirp.lag) <= 2e-3 and chirp.rms <= bd_chirp.rms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=None, help="rig config (default configs/uarm.yaml)")
    parser.add_argument(
        "--sweep", action="store_true", help="also sweep each method's settings (default encoder, 1 kHz)"
    )
    args = parser.parse_args()
    cfg = load_config(args.config)
    enc = cfg.joints[0].encoder
    default_res = EncoderScale.from_config(enc).rad_per_count
    resolutions = (
        (f"{enc.counts_per_joint_rev:.0f}", default_res),
        (f"{COARSE_COUNTS}", 2 * math.pi / COARSE_COUNTS),
    )
    motions = (section7_motion(cfg), chirp_motion(cfg.n_joints, cfg.task.trajectory.duration))
    backward = cfg.estimation.model_copy(update={"method": "backward"})
    print(
        f"machine: {platform.machine()}, Python {platform.python_version()}; default method: "
        f"{_label(cfg.estimation, cfg.estimation.method)}"
    )
    for m in motions:
        print(f"{m.name}: peak |q̇| {np.abs(m.dq).max():.3f} rad/s")
    head = (
        f"{'motion':<9} {'counts/rev':>10} {'Hz':>5} {'estimator':<26} {'RMS rad/s':>10} {'max rad/s':>10} "
        f"{'lag ms':>7} {'BD RMS':>9} {'/BD':>6}"
    )
    print(head)
    print("-" * len(head))
    for m in motions:
        for res_name, res in resolutions:
            for rate in RATES:
                bd = score(backward, m, rate, res, cfg.seed)
                for label, c in candidates(cfg.estimation):
                    s = bd if c.method == "backward" else score(c, m, rate, res, cfg.seed)
                    print(
                        f"{m.name:<9} {res_name:>10} {rate:>5.0f} {label:<26} {s.rms:>10.3g} {s.max:>10.3g} "
                        f"{s.lag * 1e3:>7.2f} {bd.rms:>9.3g} {s.rms / bd.rms:>6.3f}"
                    )
                    if (m.name, res, rate, c.method) == (
                        "section7",
                        default_res,
                        1000.0,
                        cfg.estimation.method,
                    ):
                        goal = (s.rms / bd.rms, s.lag)
    ratio, lag = goal
    met = "met" if ratio <= 0.2 and abs(lag) <= 2e-3 else "NOT met"
    print(
        f"goal (default method, section7, default encoder, 1 kHz): RMS/BD {ratio:.3f} <= 0.2 and "
        f"|lag| {abs(lag) * 1e3:.2f} ms <= 2 ms: {met}"
    )
    print_cost(cfg)
    if args.sweep:
        sweep(cfg, motions, backward, default_res, resolutions[0][0])


def print_cost(cfg: RigConfig, updates: int = 2000, repeats: int = 5) -> None:
    """Host time of one update (n joints, on the grid), median over repeats; the machine is shared."""
    q = np.cumsum(np.full((updates + 1, cfg.n_joints), 1e-4), axis=0)
    cells = []
    for label, c in candidates(cfg.estimation):
        est = make_estimator(c, cfg.n_joints, cfg.timing.rate_hz)
        times = []
        for _ in range(repeats):
            est.reset(q[0], 0.0)
            t0 = time.perf_counter()
            for k in range(1, updates + 1):
                est.update(q[k], k * cfg.timing.period)
            times.append((time.perf_counter() - t0) / updates)
        cells.append(f"{label} {statistics.median(times) * 1e6:.1f}")
    probe = np.ones(cfg.n_joints)
    t0 = time.perf_counter()
    for _ in range(updates):
        np.abs(probe)
    unit = (time.perf_counter() - t0) / updates * 1e6
    print(f"µs per update ({cfg.n_joints} joints, median of {repeats} x {updates}): " + "; ".join(cells))
    print(
        f"(one numpy call, np.abs of {cfg.n_joints} floats, took {unit:.2f} µs meanwhile: the load's scale)"
    )


def sweep(
    cfg: RigConfig, motions: tuple[Motion, ...], backward: EstimationConfig, res: float, name: str
) -> None:
    print(f"\nsweep at {name} counts/rev, 1 kHz: RMS / backward-difference RMS and lag (ms) per motion;")
    print(
        "ok = lag <= 2 ms on both and chirp RMS <= backward difference's; best = lowest section7 RMS among ok"
    )
    bd = {m.name: score(backward, m, 1000.0, res, cfg.seed) for m in motions}
    print(f"{'estimator':<26} " + " ".join(f"{m.name + ' /BD':>13} {'lag':>6}" for m in motions) + "  ok")
    best: dict[str, tuple[float, str]] = {}
    for label, c in sweep_settings(cfg.estimation):
        s7, ch = (score(c, m, 1000.0, res, cfg.seed) for m in motions)
        ok = admissible(s7, ch, bd["chirp"])
        cells = " ".join(
            f"{s.rms / bd[m.name].rms:>13.3f} {s.lag * 1e3:>6.2f}"
            for s, m in zip((s7, ch), motions, strict=True)
        )
        print(f"{label:<26} {cells}  {'ok' if ok else '--'}")
        if ok and s7.rms < best.get(c.method, (math.inf, ""))[0]:
            best[c.method] = (s7.rms, label)
    for method, (rms, label) in sorted(best.items(), key=lambda kv: kv[1][0]):
        print(f"best {method:<12} {label:<26} section7 RMS {rms:.3g} rad/s")


if __name__ == "__main__":
    main()

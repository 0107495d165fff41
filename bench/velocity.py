"""Velocity estimators on a family of rig motions: RMS and max error and lag against the true derivative.

Run: .venv/bin/python bench/velocity.py [--config PATH] [--sweep] [--quick]

Every motion is one the simulated rig really makes: the true plant (sim_backend.plant: the arm of cfg.plant
on the rule, friction, torque-constant error, τd) driven in closed loop, its torque held between samples as
the drives hold it, stepped on a FINE_HZ grid that gives the truth. The estimators see the samples,
quantised by the encoder's own conversion (rig.devices.encoder, each joint at a random sub-count phase),
and the model-based observer also the torque commanded over each interval (the previous cycle's command).
- section7: Section 7's experiment, the configured controller on the true state (the motion is the same
  whatever estimator is tested);
- section7-jitter, section7-missed: the same with each sample up to ±T/4 off its slot, or 5 % of the
  cycles missed (no sample, no new command: the drives hold the last torque);
- the others: the nominal controller (NOM: eq. (14) with F0) tracking another q1d(t) instead of the quintic:
  faster and slower quintics, holds and rest-to-rest reversals, ripples of 0.5, 2 and 5 Hz on a move and a
  hold (the velocity reverses through zero every half period), steps in acceleration, a chirp 0.2 → 8 Hz.
Each motion is made at each rate (1 kHz, 500 Hz): the torque's hold is the rate's.
Lag = the delay τ minimising RMS(v̂(t) − v(t − τ)) over the run (truth interpolated on the fine grid).
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rig.config import RigConfig
from rig.config.estimation import EstimationConfig
from rig.control import make_controller
from rig.devices.encoder import EncoderScale
from rig.estimation import make_estimator
from rig.estimation.factory import rule_model
from rig.estimation.observer import AccelerationModel, RuleModel
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.rule import RuleDynamics
from sim_backend.plant import ConstrainedPlant

FINE_HZ = 10_000
COARSE_COUNTS = 2000
RATES = (1000.0, 500.0)
LAGS = np.arange(-5e-3, 40e-3 + 1e-12, 0.1e-3)
DURATION = 4.0
JITTER = 0.25  # of a period, uniform either side of the slot
MISSED = 0.05  # fraction of cycles without a sample

# (acceleration / 2 rad/s², duration s): out at 0.6 rad/s, stop, hold, back, stop
ACCEL_STEPS = ((1.0, 0.3), (0.0, 0.4), (-1.0, 0.3), (0.0, 0.5), (-1.0, 0.3), (0.0, 0.4), (1.0, 0.3))
Shape = Callable[[float], tuple[float, float, float]]  # t -> (q1d, q̇1d, q̈1d)


@dataclass(frozen=True)
class Motion:
    name: str
    rate: float  # Hz, the control rate the motion was made at
    t: np.ndarray  # (N,) fine grid, s
    q: np.ndarray  # (N, n) rad, truth
    dq: np.ndarray  # (N, n) rad/s, truth
    samples: np.ndarray  # (K,) indices into the fine grid where the host sampled
    tau: np.ndarray  # (K, n) N·m commanded at each sample, held until the next one


# --- the shapes q1d(t) ------------------------------------------------------------------------------
def quintic(q_from: float, q_to: float, t0: float, duration: float) -> Shape:
    """Rest to rest by 10s³ − 15s⁴ + 6s⁵ over [t0, t0 + duration], held outside."""

    def f(t: float) -> tuple[float, float, float]:
        s = (t - t0) / duration
        if s <= 0.0:
            return q_from, 0.0, 0.0
        if s >= 1.0:
            return q_to, 0.0, 0.0
        d = q_to - q_from
        return (
            q_from + d * s**3 * (10 - 15 * s + 6 * s * s),
            d * s * s * (30 - 60 * s + 30 * s * s) / duration,
            d * s * (60 - 180 * s + 120 * s * s) / duration**2,
        )

    return f


def chain(*segments: tuple[float, float, float]) -> Shape:
    """Rest-to-rest quintics through waypoints: (q_to, duration, hold after) each, from the first q."""
    parts: list[tuple[float, float, Shape]] = []
    t, q = 0.0, segments[0][0]
    for q_to, duration, hold in segments[1:]:
        parts.append((t, t + duration, quintic(q, q_to, t, duration)))
        t, q = t + duration + hold, q_to

    def f(tt: float) -> tuple[float, float, float]:
        current = parts[0][2]
        for start, _, shape in parts:
            if tt >= start:
                current = shape
        return current(tt)

    return f


def ripple(base: Shape, freq_hz: float, speed: float, onset: float = 0.5) -> Shape:
    """base + w(t) (speed/ω) sin ωt, w a quintic ramp 0 → 1 over [0, onset] (no step at the start)."""
    w = 2.0 * math.pi * freq_hz
    amp = speed / w
    ramp = quintic(0.0, 1.0, 0.0, onset)

    def f(t: float) -> tuple[float, float, float]:
        b, db, ddb = base(t)
        r, dr, ddr = ramp(t)
        s, c = math.sin(w * t), math.cos(w * t)
        return (
            b + amp * r * s,
            db + amp * (dr * s + r * w * c),
            ddb + amp * (ddr * s + 2 * dr * w * c - r * w * w * s),
        )

    return f


def accel_steps(q0: float, steps: tuple[tuple[float, float], ...]) -> Shape:
    """Piecewise-constant acceleration: (a rad/s², duration s) each, integrated exactly; held after."""
    knots = [(0.0, q0, 0.0)]
    for a, d in steps:
        t, q, v = knots[-1]
        knots.append((t + d, q + v * d + 0.5 * a * d * d, v + a * d))
    accels = [a for a, _ in steps] + [0.0]

    def f(t: float) -> tuple[float, float, float]:
        i = max(0, min(len(steps), int(np.searchsorted([k[0] for k in knots], t, side="right")) - 1))
        t0, q, v = knots[i]
        a = accels[i]
        dt = t - t0
        return q + v * dt + 0.5 * a * dt * dt, v + a * dt, a

    return f


def chirp(centre: float, speed: float, f0: float, f1: float, duration: float, onset: float = 0.5) -> Shape:
    """centre + w(t) A(t) sin φ(t), f sweeping f0 → f1 linearly, A = speed/φ' (constant speed amplitude)."""
    k = (f1 - f0) / duration
    ramp = quintic(0.0, 1.0, 0.0, onset)

    def f(t: float) -> tuple[float, float, float]:
        phase = 2 * math.pi * (f0 * t + 0.5 * k * t * t)
        w = 2 * math.pi * (f0 + k * t)
        dw = 2 * math.pi * k
        amp, damp, ddamp = speed / w, -speed * dw / w**2, 2 * speed * dw * dw / w**3
        s, c = math.sin(phase), math.cos(phase)
        x = amp * s
        dx = damp * s + amp * w * c
        ddx = ddamp * s + 2 * damp * w * c + amp * (dw * c - w * w * s)
        r, dr, ddr = ramp(t)
        return centre + r * x, dr * x + r * dx, ddr * x + 2 * dr * dx + r * ddx

    return f


def shapes(cfg: RigConfig) -> dict[str, Shape]:
    """The family's q1d(t) on cfg's rule: the travel of Section 7 and parts of it."""
    con = LineConstraint.from_config(cfg)
    traj = cfg.task.trajectory
    qa = float(con.inverse_kinematics(*traj.start, traj.elbow)[0])
    qb = float(con.inverse_kinematics(*traj.end, traj.elbow)[0])
    mid = 0.5 * (qa + qb)
    span = qb - qa
    slow_move = quintic(qa, qa + 0.5 * span, 0.0, 2.0)
    step = math.copysign(2.0, span)  # rad/s², towards the end point
    return {
        "quintic-fast": quintic(qa, qb, 0.2, 1.5),
        "quintic-slow": quintic(mid - 0.1 * span, mid + 0.1 * span, 0.0, DURATION),
        "hold-reverse": chain(
            (qa, 0.0, 0.0),
            (qa + 0.35 * span, 0.8, 0.4),
            (qa + 0.15 * span, 0.5, 0.0),
            (qa + 0.6 * span, 0.9, 0.3),
            (qa + 0.4 * span, 0.6, 0.0),
        ),
        "ripple-0.5Hz": ripple(slow_move, 0.5, 0.15),
        "ripple-2Hz": ripple(slow_move, 2.0, 0.1),
        "ripple-5Hz": ripple(slow_move, 5.0, 0.1),
        "accel-steps": accel_steps(qa + 0.05 * span, tuple((a * step, d) for a, d in ACCEL_STEPS)),
        "chirp": chirp(mid, 0.1, 0.2, 8.0, DURATION),
    }


class ShapeReference:
    """What the controller reads from its reference (q1(t)), for a shape instead of the quintic."""

    def __init__(self, shape: Shape) -> None:
        self.q1 = shape


# --- making a motion ---------------------------------------------------------------------------------
def sample_slots(rate: float, kind: str, rng: np.random.Generator, fine_hz: int = FINE_HZ) -> np.ndarray:
    """Fine-grid indices of the host's samples: on the slots, jittered around them, or with some missed."""
    per = fine_hz / rate
    if abs(per - round(per)) > 1e-9:
        raise SystemExit(f"rate {rate:g} Hz does not divide the {fine_hz} Hz truth grid")
    per = round(per)
    slots = np.arange(0, round(DURATION * fine_hz) + 1, per)
    if kind == "jitter":
        off = rng.integers(-round(JITTER * per), round(JITTER * per) + 1, size=slots.size)
        off[0] = 0
        slots = slots + off
        slots[-1] = min(slots[-1], slots[-2] + 2 * per)
        slots = np.maximum.accumulate(slots)  # still increasing (off < per/2)
    elif kind == "missed":
        keep = rng.random(slots.size) >= MISSED
        keep[0] = True
        slots = slots[keep]
    return slots


def drive(
    cfg: RigConfig, name: str, rate: float, shape: Shape | None, slots_kind: str = "regular",
    fine_hz: int = FINE_HZ,
) -> Motion:
    """Run the plant in closed loop at `rate` (samples at sample_slots) and record the fine truth."""
    rng = np.random.default_rng(cfg.seed + 17)
    slots = sample_slots(rate, slots_kind, rng, fine_hz)
    plant = ConstrainedPlant(cfg)
    ctrl = make_controller(cfg, None if shape is None else "nom")
    if shape is not None:
        ctrl.reference = ShapeReference(shape)  # type: ignore[assignment]
        q1, dq1, _ = shape(0.0)
        plant.reset(q1=q1, dq1=dq1)
    n_fine = int(slots[-1]) + 1
    q = np.empty((n_fine, cfg.n_joints))
    dq = np.empty_like(q)
    tau_log = np.empty((slots.size, cfg.n_joints))
    h = 1.0 / fine_hz
    nominal = 1.0 / rate
    k = 0
    last_t = -nominal
    tau = np.zeros(cfg.n_joints)
    for i in range(n_fine):
        s = plant.state
        q[i], dq[i] = s.q, s.dq
        if k < slots.size and slots[k] == i:
            tau = ctrl.update(s.t, s.q, s.dq, s.wrench, s.t - last_t).tau
            tau_log[k] = tau
            last_t = s.t
            k += 1
        if i + 1 < n_fine:
            plant.step(tau, h)
    return Motion(name, rate, np.arange(n_fine) * h, q, dq, slots, tau_log)


def family(
    cfg: RigConfig, rate: float, fine_hz: int = FINE_HZ, names: tuple[str, ...] | None = None
) -> list[Motion]:
    """The family at `rate` (all of it, or the motions named)."""
    out = []
    todo: list[tuple[str, Shape | None, str]] = [
        ("section7", None, "regular"),
        ("section7-jitter", None, "jitter"),
        ("section7-missed", None, "missed"),
    ]
    todo += [(name, shape, "regular") for name, shape in shapes(cfg).items()]
    for name, shape, kind in todo:
        if names is None or name in names:
            out.append(drive(cfg, name, rate, shape, kind, fine_hz))
    return out


# --- scoring -----------------------------------------------------------------------------------------
def quantise(q: np.ndarray, rad_per_count: float, rng: np.random.Generator) -> np.ndarray:
    """What the host reads: the encoder's floor-of-counts conversion, each joint at a random phase."""
    out = np.empty_like(q)
    for j in range(q.shape[1]):
        scale = EncoderScale(rad_per_count, 1, float(rng.uniform(0.0, rad_per_count)))
        out[:, j] = [scale.to_angle(scale.to_counts(float(v))) for v in q[:, j]]
    return out


@dataclass(frozen=True)
class Candidate:
    label: str
    config: EstimationConfig
    model: AccelerationModel | None = None  # the observer's, when not the rig's nominal one
    torque: bool = True  # the observer is given the torque


def run(c: Candidate, cfg: RigConfig, motion: Motion, qm: np.ndarray, res: float) -> np.ndarray:
    """The estimates at the motion's samples; the observer gets each interval's held torque."""
    t = motion.t[motion.samples]
    model = c.model
    if c.config.method == "observer" and model is None:
        model = rule_model(cfg)
    est = make_estimator(c.config, qm.shape[1], motion.rate, res, model=model)
    v = np.empty_like(qm)
    est.reset(qm[0], float(t[0]))
    v[0] = est.velocity
    for i in range(1, t.size):
        v[i] = est.update(qm[i], float(t[i]), motion.tau[i - 1] if c.torque else None)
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


def score(c: Candidate, cfg: RigConfig, motion: Motion, res: float, with_lag: bool = True) -> Score:
    qm = quantise(motion.q[motion.samples], res, np.random.default_rng(cfg.seed))
    v = run(c, cfg, motion, qm, res)
    err = v - motion.dq[motion.samples]
    lag = lag_of(v, motion.t[motion.samples], motion) if with_lag else math.nan
    return Score(float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err))), lag)


def scaled_model(cfg: RigConfig, factor: float) -> RuleModel:
    """The observer's model with every link's mass and inertia × factor: a wrong model on purpose."""
    arm = PlanarArm.from_config(cfg)
    wrong = PlanarArm(arm.masses * factor, arm.inertias * factor, arm.lengths, arm.coms, arm.gravity)
    return RuleModel(RuleDynamics(wrong, LineConstraint.from_config(cfg)))


def _label(c: EstimationConfig) -> str:
    m = c.method
    if m == "butterworth":
        return f"butterworth {c.butterworth.order}/{c.butterworth.cutoff_hz:g}Hz"
    if m == "savgol":
        return f"savgol {c.savgol.window_s * 1e3:g}ms p={c.savgol.polyorder}"
    if m == "tracking":
        return f"tracking o{c.tracking.order}/{c.tracking.bandwidth_hz:.3g}Hz"
    if m == "levant":
        return f"levant L={c.levant.lipschitz:g}"
    if m == "observer":
        return f"observer {c.observer.bandwidth_hz:g}Hz"
    return m


def candidates(cfg: RigConfig) -> list[Candidate]:
    """Every method with the config's settings; the observer also with masses ±20 % and without torque."""
    base = cfg.estimation
    rows = []
    for method in ("backward", "butterworth", "savgol", "tracking", "levant", "observer"):
        c = base.model_copy(update={"method": method})
        rows.append(Candidate(_label(c), c))
    obs = rows[-1].config
    rows.append(Candidate(_label(obs) + " m×0.8", obs, scaled_model(cfg, 0.8)))
    rows.append(Candidate(_label(obs) + " m×1.2", obs, scaled_model(cfg, 1.2)))
    rows.append(Candidate(_label(obs) + " no τ", obs, torque=False))
    return rows


def sweep_settings(base: EstimationConfig) -> list[Candidate]:
    rows: list[Candidate] = []

    def add(method: str, **upd: object) -> None:
        sub = getattr(base, method).model_copy(update=upd)
        c = base.model_copy(update={"method": method, method: sub})
        rows.append(Candidate(_label(c), c))

    for w in (0.015, 0.020, 0.030):
        add("savgol", window_s=w, polyorder=2)
    for bw in (20.0, 30.0, 50.0, 80.0):
        add("tracking", order=3, bandwidth_hz=bw)
    for bw in (8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0):
        add("observer", bandwidth_hz=bw)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=None, help="rig config (default configs/uarm.yaml)")
    parser.add_argument("--sweep", action="store_true", help="also sweep settings (default encoder, 1 kHz)")
    parser.add_argument("--quick", action="store_true", help="only the default encoder at 1 kHz")
    args = parser.parse_args()
    cfg = load_config(args.config)
    enc = cfg.joints[0].encoder
    default_res = EncoderScale.from_config(enc).rad_per_count
    resolutions = [(f"{enc.counts_per_joint_rev:.0f}", default_res)]
    rates: tuple[float, ...] = (cfg.timing.rate_hz,)
    if not args.quick:
        resolutions.append((f"{COARSE_COUNTS}", 2 * math.pi / COARSE_COUNTS))
        rates = RATES
    print(
        f"machine: {platform.machine()}, Python {platform.python_version()}; default method: "
        f"{_label(cfg.estimation)}; truth at {FINE_HZ} Hz, {DURATION:g} s per motion"
    )
    cands = candidates(cfg)
    default_label = _label(cfg.estimation)
    head = (
        f"{'motion':<16} {'counts':>6} {'Hz':>5} {'estimator':<28} {'RMS rad/s':>10} {'max rad/s':>10} "
        f"{'lag ms':>7} {'BD RMS':>9} {'/BD':>6}"
    )
    goal_rows: list[tuple[str, float, float]] = []
    motions_1k: list[Motion] = []
    for rate in rates:
        t0 = time.perf_counter()
        motions = family(cfg, rate)
        print(f"\n{rate:g} Hz: {len(motions)} motions made in {time.perf_counter() - t0:.1f} s; peak |q̇| "
              + ", ".join(f"{m.name} {np.abs(m.dq).max():.2f}" for m in motions) + " rad/s")
        if rate == cfg.timing.rate_hz:
            motions_1k = motions
        print(head)
        print("-" * len(head))
        for m in motions:
            for res_name, res in resolutions:
                bd = score(cands[0], cfg, m, res)
                for c in cands:
                    s = bd if c is cands[0] else score(c, cfg, m, res)
                    print(
                        f"{m.name:<16} {res_name:>6} {rate:>5.0f} {c.label:<28} {s.rms:>10.3g} "
                        f"{s.max:>10.3g} "
                        f"{s.lag * 1e3:>7.2f} {bd.rms:>9.3g} {s.rms / bd.rms:>6.3f}"
                    )
                    if c.label == default_label and res == default_res and rate == cfg.timing.rate_hz:
                        goal_rows.append((m.name, s.rms / bd.rms, s.lag))
    print(f"\ngoal for the default ({default_label}, default encoder, {cfg.timing.rate_hz:g} Hz): "
          "RMS/BD <= 0.2 on every motion, <= 0.07 on section7, |lag| <= 2 ms")
    ok_all = True
    for name, ratio, lag in goal_rows:
        bound = 0.07 if name == "section7" else 0.2
        ok = ratio <= bound and abs(lag) <= 2e-3
        ok_all &= ok
        verdict = "met" if ok else "NOT met"
        print(f"  {name:<16} /BD {ratio:.3f} (<= {bound}) lag {lag * 1e3:+.2f} ms  {verdict}")
    print(f"goal {'met' if ok_all else 'NOT met'} on every motion")
    print_cost(cfg, cands)
    if args.sweep:
        sweep(cfg, motions_1k, default_res)


def print_cost(cfg: RigConfig, cands: list[Candidate], updates: int = 2000, repeats: int = 5) -> None:
    """Host time of one update (n joints, on the grid), median over repeats; the machine is shared."""
    q = np.cumsum(np.full((updates + 1, cfg.n_joints), 1e-4), axis=0)
    tau = np.full(cfg.n_joints, 0.05)
    cells = []
    for c in cands:
        if "m×" in c.label:
            continue
        model = rule_model(cfg) if c.config.method == "observer" else None
        est = make_estimator(c.config, cfg.n_joints, cfg.timing.rate_hz, model=model)
        arg = tau if c.torque else None
        times = []
        for _ in range(repeats):
            est.reset(q[0], 0.0)
            t0 = time.perf_counter()
            for k in range(1, updates + 1):
                est.update(q[k], k * cfg.timing.period, arg)
            times.append((time.perf_counter() - t0) / updates)
        cells.append(f"{c.label} {statistics.median(times) * 1e6:.1f}")
    probe = np.ones(cfg.n_joints)
    t0 = time.perf_counter()
    for _ in range(updates):
        np.abs(probe)
    unit = (time.perf_counter() - t0) / updates * 1e6
    print(f"µs per update ({cfg.n_joints} joints, median of {repeats} x {updates}): " + "; ".join(cells))
    print(f"(one numpy call, np.abs of {cfg.n_joints} floats, took {unit:.2f} µs meanwhile: the load's "
          "scale)")


def sweep(cfg: RigConfig, motions: list[Motion], res: float) -> None:
    """Each setting's worst RMS/BD over the family and its worst lag, default encoder and rate."""
    print(f"\nsweep, default encoder, {cfg.timing.rate_hz:g} Hz: RMS / backward difference per motion")
    backward = Candidate("backward", cfg.estimation.model_copy(update={"method": "backward"}))
    bd = {m.name: score(backward, cfg, m, res, with_lag=False).rms for m in motions}
    names = " ".join(f"{m.name[:9]:>9}" for m in motions)
    print(f"{'estimator':<24} {names} {'worst':>6} {'lag ms':>6}")
    for c in sweep_settings(cfg.estimation):
        ratios, lags = [], []
        for m in motions:
            s = score(c, cfg, m, res)
            ratios.append(s.rms / bd[m.name])
            lags.append(abs(s.lag))
        print(f"{c.label:<24} " + " ".join(f"{r:>9.3f}" for r in ratios) + f" {max(ratios):>6.3f} "
              f"{max(lags) * 1e3:>6.2f}")


if __name__ == "__main__":
    main()

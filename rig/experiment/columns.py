"""The columns of samples.csv: one row per control cycle, SI units (angles in rad, torques in N·m)."""

from __future__ import annotations

WRENCH = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def sample_columns(n: int) -> list[str]:
    j = range(1, n + 1)
    return [
        "cycle",
        "t",
        *(f"q{i}" for i in j),  # measured (encoder)
        *(f"dq{i}" for i in j),  # estimated
        *(f"qd{i}" for i in j),  # reference
        *(f"dqd{i}" for i in j),
        "x1",  # eq. (7)
        "x2",
        *(f"tau{i}" for i in j),  # commanded
        *(f"tau_d{i}" for i in j),  # disturbance (simulation only, else nan)
        *(f"q_true{i}" for i in j),  # the plant's true state (simulation only, else nan)
        *(f"dq_true{i}" for i in j),
        "lambda1",  # λ of eq. (4): the multipliers of φ the controller maps [Fx, Mz] to (rig.model.contact)
        "lambda2",
        "lambda_c1",
        "lambda_c2",
        *WRENCH,  # the sensor's wrench, N and N·m
        "wrench_valid",
        "theta_norm",
        "compute_us",  # host CPU after the state is in: estimation + supervisor + control + encode
        "missing",  # state frames missing this cycle
        "stale",  # state frames of another cycle received this cycle
        "overrun",  # 1 when the wall-clock cycle overran its period
    ]

"""A task that cannot run is refused at load time, with the key path in the message."""

import copy

import pytest

from rig.config import ConfigError
from rig.loading import config_from_dict


def _load(raw, **constraint):
    data = copy.deepcopy(raw)
    data["task"]["constraint"].update(constraint)
    return config_from_dict(data, "test.yaml")


def test_default_task_is_accepted(raw):
    assert _load(raw).task.constraint.beta is None


def test_printed_beta_and_b_are_rejected_at_the_default_tolerance(raw):
    # the paper's points are 0.59 mm (start) and 0.57 mm (end) from y = -3.57 x + 2.02; default 0.1 mm
    with pytest.raises(ConfigError) as info:
        _load(raw, beta=-3.57, b=2.02)
    msg = str(info.value)
    assert msg.startswith("test.yaml: invalid task: task.trajectory.start")
    assert "0.593 mm" in msg and "task.constraint.on_line_tolerance" in msg


def test_printed_beta_and_b_pass_with_a_1_mm_tolerance(raw):
    cfg = _load(raw, beta=-3.57, b=2.02, on_line_tolerance=1e-3)
    assert cfg.task.constraint.beta == -3.57


def test_far_end_point_is_out_of_reach(raw):
    data = copy.deepcopy(raw)
    data["task"]["trajectory"]["end"] = [0.75, -0.6]  # on the line through the start, 0.8 m out
    data["task"]["trajectory"]["start"] = [0.46, 0.38]
    data["task"]["constraint"].update(beta=(-0.6 - 0.38) / (0.75 - 0.46), b=0.38 + 0.46 * 0.98 / 0.29)
    with pytest.raises(ConfigError, match=r"task\.trajectory\.end: \(0\.75, -0\.6\) m is out of reach"):
        config_from_dict(data, "test.yaml")


def test_half_given_line_is_rejected(raw):
    with pytest.raises(ConfigError, match="task.constraint: give both beta and b"):
        _load(raw, beta=-3.57)


def test_joint_limit_on_the_path_is_named(raw):
    data = copy.deepcopy(raw)
    data["joints"][1]["position_limits_deg"] = [-150.0, 60.0]  # the path needs q2 up to 82 deg
    with pytest.raises(ConfigError, match=r"joints\.1\.position_limits_deg: the reference needs q2 = "):
        config_from_dict(data, "test.yaml")


def test_other_elbow_is_checked_too(raw):
    data = copy.deepcopy(raw)
    data["task"]["trajectory"]["elbow"] = "negative"
    with pytest.raises(ConfigError, match=r"task\.trajectory\.end: with elbow .negative. .* other branch"):
        config_from_dict(data, "test.yaml")


def test_a_rule_that_crosses_the_arm_is_refused(raw):
    """Issue 12's case: with the base on one side of y = -x - 0.15 and elbow and wrist on the other, the
    links would have to pass through the rule; the old check let it run."""
    data = copy.deepcopy(raw)
    data["task"]["constraint"].update(beta=-1.0, b=-0.15)
    data["task"]["trajectory"].update(start=[0.0, -0.15], end=[0.06, -0.21])
    with pytest.raises(ConfigError) as info:
        config_from_dict(data, "test.yaml")
    msg = str(info.value)
    assert msg.startswith("test.yaml: invalid task: task.constraint: at q1 = ")
    assert "lies on the far side of the rule y = -1 x + -0.15 from the wrist" in msg
    assert "a link would have to pass through the rule" in msg


def test_no_accepted_task_has_a_joint_across_the_rule(raw):
    """Random rules and end points: whatever validate_task accepts keeps base, elbow and wrist strictly on
    one side of the rule along the whole reference (checked here independently, at 4x the check's samples)."""
    import math

    import numpy as np

    from rig.model.constraint import LineConstraint

    rng = np.random.default_rng(12)
    accepted = refused_for_side = 0
    for _ in range(400):
        x0, y0 = rng.uniform(-0.5, 0.6), rng.uniform(-0.5, 0.6)
        beta = math.tan(rng.uniform(-1.4, 1.4))
        x1 = x0 + rng.uniform(0.02, 0.12) * rng.choice([-1, 1])
        data = copy.deepcopy(raw)
        data["task"]["constraint"].update(beta=float(beta), b=float(y0 - beta * x0))
        end = [float(x1), float(y0 + beta * (x1 - x0))]
        data["task"]["trajectory"].update(start=[float(x0), float(y0)], end=end,
                                          elbow=str(rng.choice(["positive", "negative"])))
        try:
            cfg = config_from_dict(data, "random.yaml")
        except ConfigError as exc:
            refused_for_side += "task.constraint: at q1" in str(exc)
            continue
        accepted += 1
        con = LineConstraint.from_config(cfg)
        q_start = con.inverse_kinematics(x0, y0, cfg.task.trajectory.elbow)[0]
        q_end = con.inverse_kinematics(*cfg.task.trajectory.end, cfg.task.trajectory.elbow)[0]
        for q1 in np.linspace(q_start, q_end, 801):
            q = con.full(float(q1))
            t1, t2 = q[0], q[0] + q[1]
            elbow = (con.l1 * math.cos(t1), con.l1 * math.sin(t1))
            wrist = (elbow[0] + con.l2 * math.cos(t2), elbow[1] + con.l2 * math.sin(t2))
            side = np.sign(con.distance(*wrist))
            assert side * con.distance(0.0, 0.0) > 0 and side * con.distance(*elbow) > 0, (data["task"], q1)
    assert accepted > 20 and refused_for_side > 0  # both outcomes are exercised (58 and 4 with this seed)

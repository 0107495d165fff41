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

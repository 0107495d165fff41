"""No value can blind a check: every number is finite, typed without coercion and within its physical range,
refused at load with its key path (issue 12, items 1a, 2, 3)."""

import math

import pytest


def _set(path: str, value):
    def mutate(d):
        node = d
        *parents, leaf = path.split(".")
        for key in parents:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if isinstance(node, list):
            node[int(leaf)] = value
        else:
            node[leaf] = value
    return mutate


NAN, INF = math.nan, math.inf


@pytest.mark.parametrize(("path", "value", "key"), [
    # 1a: NaN switched the supervisor off
    ("sensor.zero_offsets", [NAN, 0, 0, 0, 0, 0], "sensor.zero_offsets.0"),
    ("joints.0.encoder.zero_offset_deg", NAN, "joints.0.encoder.zero_offset_deg"),
    # 2: infinite limits
    ("joints.1.velocity_limit", INF, "joints.1.velocity_limit"),
    ("joints.2.position_limits_deg", [-INF, INF], "joints.2.position_limits_deg.0"),
    ("safety.tracking_error_limit_deg", INF, "safety.tracking_error_limit_deg"),
    ("safety.heartbeat_timeout_s", INF, "safety.heartbeat_timeout_s"),
    ("timing.rate_hz", INF, "timing.rate_hz"),
    ("arm.gravity", [NAN, 0.0], "arm.gravity.0"),
    ("task.trajectory.start", [0.46, NAN], "task.trajectory.start.1"),
    ("control.k0", -INF, "control.k0"),
])
def test_a_non_finite_number_is_refused_with_its_key_path(config_error, path, value, key):
    msg = config_error(_set(path, value))
    assert f"  {key}: Input should be a finite number" in msg, msg
    assert "Traceback" not in msg


@pytest.mark.parametrize(("path", "value", "key", "expect"), [
    ("timing.rate_hz", "1000", "timing.rate_hz", "valid number"),  # 3: no coercion from a string
    ("timing.rate_hz", True, "timing.rate_hz", "valid number"),  # ... nor from a bool
    ("joints.0.node_id", 1.0, "joints.0.node_id", "valid integer"),  # a float is not an int
    ("joints.0.encoder.sign", True, "joints.0.encoder.sign", "valid integer"),  # True is not +1
    ("safety.missing_cycles", "5", "safety.missing_cycles", "valid integer"),
    ("task.disturbance.enabled", "yes please", "task.disturbance.enabled", "valid boolean"),
    ("task.disturbance.enabled", 1, "task.disturbance.enabled", "valid boolean"),
    ("estimation.tracking.order", 2.0, "estimation.tracking.order", "valid integer"),
    ("name", 7, "name", "valid string"),
])
def test_a_wrong_type_is_refused_not_coerced(config_error, path, value, key, expect):
    msg = config_error(_set(path, value))
    assert f"  {key}: Input should be a {expect}" in msg, msg


@pytest.mark.parametrize(("path", "value", "fragment"), [
    ("joints.0.velocity_limit", 1e6, "joints.0.velocity_limit: 1000000.0 rad/s moves"),
    ("joints.0.position_limits_deg", [-400.0, 150.0], "reach beyond one turn"),
    ("joints.0.motor.torque_limit", 5.0, "joints.0.motor.torque_limit: Input should be less than or equal"),
    ("arm.gravity", [0.0, -19.6], "more than Earth's"),
    ("timing.rate_hz", 1e9, "timing.rate_hz: Input should be less than or equal to 10000"),
    ("safety.heartbeat_timeout_s", 1e6, "the heartbeat counter's wrap"),
    ("safety.tracking_error_limit_deg", 720.0, "safety.tracking_error_limit_deg: Input should be less"),
    ("safety.frozen_cycles", 10**9, "safety.frozen_cycles: 1000000000 cycles is longer than one second"),
    ("safety.overrun_cycles", 10**6, "safety.overrun_cycles: 1000000 cycles"),
    ("task.disturbance.amplitudes", [5.0, 0.1, 0.1], "task.disturbance.amplitudes.0: 5.0 N·m is beyond"),
    ("task.disturbance.frequencies_hz", [600.0, 1.0, 1.0], "Nyquist"),
    ("task.force_reference", [25.0, 0.0], "task.force_reference.0: 25.0 is not inside"),
    ("plant.substeps", 10**12, "plant.substeps: Input should be less than or equal to 1000"),
    ("control.rho", [0.75, 0.0, 0.75], "control.rho.1: Input should be greater than 0"),
    ("seed", -1, "seed: Input should be greater than or equal to 0"),
    ("name", "../../etc", "name: String should match pattern"),
])
def test_a_value_beyond_its_physical_range_is_refused(config_error, path, value, fragment):
    assert fragment in config_error(_set(path, value))


def test_off_is_null_never_infinity(config_error, raw):
    """frozen_cycles: null is the documented 'off'; .inf is not a way to say it."""
    from rig.loading import config_from_dict

    raw["safety"]["frozen_cycles"] = None
    assert config_from_dict(raw, "test.yaml").safety.frozen_cycles is None
    assert "safety.frozen_cycles" in config_error(_set("safety.frozen_cycles", INF))


def test_rig_config_no_longer_imports_the_model():
    """The config is a pure schema: importing it loads neither rig.model nor rig.estimation."""
    import subprocess
    import sys

    code = ("import sys, rig.config; bad = [m for m in sys.modules if m.startswith(('rig.model', "
            "'rig.estimation', 'rig.loading'))]; print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr

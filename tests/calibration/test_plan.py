"""Load plans: the wrench of a hung mass, and the refusals that come before anything is measured."""

import numpy as np
import pytest

from rig.calibration.checks import check_design, check_ranges, full_scale
from rig.calibration.errors import LoadOutOfRange, PlanError, RankDeficientPlan
from rig.calibration.plan import G, hung_mass_wrench, parse_direction, plan_from_dict


def plan_of(*steps, **extra):
    return plan_from_dict({"name": "t", "steps": list(steps), **extra}, "t.yaml")


def test_hung_mass_wrench_is_force_and_its_moment_about_the_origin():
    # 0.5 kg pulling +X through (0, 40 mm, 0): f = (m g, 0, 0), M = r x f = (0, 0, -0.04 m g).
    w = hung_mass_wrench(0.5, parse_direction("+X"), np.array([0.0, 0.04, 0.0]))
    np.testing.assert_allclose(w, [0.5 * G, 0, 0, 0, 0, -0.04 * 0.5 * G], atol=1e-15)
    # a load pulling -Z at (30, 0, 0) mm: M = (0.03, 0, 0) x (0, 0, -m g) = (0, +0.03 m g, 0)
    w = hung_mass_wrench(1.0, parse_direction("-z"), np.array([0.03, 0.0, 0.0]))
    np.testing.assert_allclose(w, [0, 0, -G, 0, 0.03 * G, 0], atol=1e-15)
    assert G == 9.80665


def test_at_mm_and_vector_directions_agree_with_si():
    p = plan_of({"mass": 0.2, "direction": [0, 2, 0], "at_mm": [10, 0, 0]},
                {"mass": 0.2, "direction": "+Y", "at": [0.01, 0, 0]})
    np.testing.assert_allclose(p.steps[0].wrench, p.steps[1].wrench, atol=1e-15)
    assert "hang 0.2 kg pulling +Y at (10, 0, 0) mm" == p.steps[1].text


@pytest.mark.parametrize(("step", "match"), [
    ({"mass": 0.5}, r"step 2: a step needs wrench, or both mass and direction"),
    ({"mass": 0.5, "direction": "+W"}, r"step 2: direction '\+W'"),
    ({"mass": 0.5, "direction": "+X", "wrench": [0] * 6}, r"step 2: give either wrench"),
    ({"mass": -1, "direction": "+X"}, r"step 2\.mass: Input should be greater than 0"),
    ({"wrench": [1, 2, 3]}, r"step 2\.wrench"),
    ({"mass": 1, "direction": "+X", "colour": "red"}, r"step 2\.colour: unknown key"),
])
def test_bad_steps_are_named_by_their_number(step, match):
    with pytest.raises(PlanError, match=match):
        plan_of({"mass": 0.1, "direction": "+X"}, step)


def test_a_load_beyond_table_1_names_the_step_and_axis(sensor):
    fs = full_scale(sensor)  # Fx 44.1 N (Table 1)
    with pytest.raises(LoadOutOfRange, match=r"step 2 .*Fx = 49.03 N is beyond the sensor's range ±44.1 N"):
        check_ranges(plan_of({"mass": 1.0, "direction": "+X"}, {"mass": 5.0, "direction": "+X"}), sensor)
    assert fs[0] == pytest.approx(44.1)


def test_a_load_within_each_axis_but_overloading_a_channel_is_refused(sensor):
    # 1 kg pulling +Z at 40 mm on Y: Fz 9.8 N (38 % FS) and Mx 0.39 N·m (77 % FS), but channels 4-6 carry
    # -28.9 Mx +- 0.577 Fz, i.e. -17 N on F5: beyond a pair's 14.7 N.
    plan = plan_of({"mass": 1.0, "direction": "+Z", "at_mm": [0, 40, 0]})
    with pytest.raises(LoadOutOfRange, match=r"step 1 .*channel F\d would carry -1[67]\.\d+ N"):
        check_ranges(plan, sensor)


def test_the_example_plan_is_in_range_and_well_conditioned(plan, sensor):
    check_ranges(plan, sensor)
    assert check_design(plan, sensor) < 20  # loads of 10-40 % FS on every axis: cond 12.9
    assert len(plan.fit_steps) == 36 and len(plan.validation_steps) == 6


def test_forces_only_plan_names_the_moments_it_never_varies(sensor):
    plan = plan_of(*({"mass": m, "direction": d} for m in (0.5, 1.0) for d in ("+X", "-Y", "+Z")))
    with pytest.raises(RankDeficientPlan) as err:
        check_design(plan, sensor)
    msg = str(err.value)
    assert "Mx is never varied" in msg and "My is never varied" in msg and "Mz is never varied" in msg
    assert "Fx" not in msg.split("matrix:")[1]


def test_axes_that_only_vary_together_are_named(sensor):
    # every +X load hangs at the same z = 40 mm, so My = 0.04 Fx in every step: that pair is one direction.
    # In FS units Fx/FS - c My/FS is constant with c = FS_My / (0.04 m FS_Fx) = 0.679 / 1.764 = 0.385.
    steps = [{"mass": m, "direction": "+X", "at_mm": [0, 0, 40]} for m in (0.5, 1.0)]
    steps += [{"mass": 0.5, "direction": "+Y", "at_mm": a} for a in ([0, 0, 0], [40, 0, 0], [0, 0, 40])]
    steps += [{"mass": 0.5, "direction": "+Z", "at_mm": a} for a in ([0, 0, 0], [0, 40, 0])]
    with pytest.raises(RankDeficientPlan, match=r"Fx and My only ever vary together \(\+1·Fx/FS -0.385·My"):
        check_design(plan_of(*steps), sensor)


def test_validation_steps_do_not_make_a_design_full_rank(plan, sensor):
    # the example plan with every moment-producing fit step turned into a validation step
    steps = [{"wrench": list(s.wrench), "validation": s.validation or bool(np.any(s.wrench[3:]))}
             for s in plan.steps]
    with pytest.raises(RankDeficientPlan, match="validation steps do not count"):
        check_design(plan_of(*steps), sensor)


def test_capture_overrides_are_validated():
    p = plan_of({"mass": 0.1, "direction": "+X"})
    assert p.with_capture(samples=50, steady_threshold=None).capture.samples == 50
    with pytest.raises(PlanError, match=r"samples: Input should be greater than or equal to 10"):
        p.with_capture(samples=3)

"""rig jog by the keys (issue 21 item 4), headless: Textual's pilot presses keys into JogApp over KeyJog's
control loop on the embedded simulated rig (lockstep paced to the wall clock, on its own thread). A held
key moves the tip along the rule, the motion stops within the deadman window of the last key (in the
loop's own time), `e` and `q` end in the safe state, and so does an exception in the UI; a failed loop
ends the screen with its error."""

from __future__ import annotations

import asyncio
import time

import pytest

pytest.importorskip("textual")

from textual import events  # noqa: E402

from rig.errors import RigError  # noqa: E402
from rig.experiment.jog import KeyJog  # noqa: E402
from rig.experiment.jog_motion import DEADMAN_S, STOP_S  # noqa: E402
from rig.model.rule_pose import where_is  # noqa: E402
from rig.monitor.jog import JogApp  # noqa: E402

WAIT_S = 20.0  # bound on waiting for the loop thread to reach a state (a loaded 2-core CI)


async def _until(pilot, what: str, cond) -> None:
    end = time.monotonic() + WAIT_S
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"not within {WAIT_S:g} s: {what}")
        await pilot.pause(0.01)


async def _hold(pilot, key: str, repeats: int = 10, gap_s: float = 0.03) -> None:
    """A held key as a terminal sends it: the press and its repeats, ~30 a second. Posted as the driver
    posts them: pilot.press waits for the process to idle after each key, which a running loop never is."""
    for _ in range(repeats):
        pilot.app.post_message(events.Key(key, None))
        await pilot.pause(gap_s)


def _tip_m(cfg, jog: KeyJog) -> float:
    return where_is(cfg, jog.shown.q)[0]


def _run(app: JogApp, script) -> None:
    async def main():
        async with app.run_test(size=(160, 20)) as pilot:
            await _until(pilot, "the first cycle", lambda: app.jog.shown is not None)
            await script(pilot)

    asyncio.run(main())


def test_a_held_key_moves_the_tip_and_it_stops_when_the_keys_stop(run_cfg, captured_sim, safe_state):
    cfg = run_cfg
    seen: dict[str, float] = {}

    async def script(pilot):
        jog = app.jog
        motion = jog.motion
        seen["before"] = _tip_m(cfg, jog)
        await _hold(pilot, "right")
        await _until(pilot, "the keys' target back to zero", lambda: motion.released_t is not None)
        await _until(pilot, "the reference at rest", lambda: motion.rest_t is not None
                     and motion.rest_t >= motion.released_t)
        seen["key_t"], seen["released_t"], seen["rest_t"] = motion.key_t, motion.released_t, motion.rest_t
        seen["period"] = cfg.timing.period
        # the arm follows the reference: wait for its tip to be past where it started by a margin
        await _until(pilot, "the tip moved", lambda: _tip_m(cfg, jog) > seen["before"] + 2e-3)
        assert "along the rule" in app.text() and "Fx" in app.text()
        await pilot.press("q")

    with KeyJog(cfg, backend="sim", pace=True) as jog:
        app = JogApp(jog)
        _run(app, script)
    p = seen["period"]
    # In the loop's time (t = k·period in lockstep): the target is zero at the first cycle DEADMAN_S after
    # the last key the loop took, and the reference still one deceleration later, within STOP_S. One
    # period of slack each: the cycle boundaries, and the float sums of k·period.
    assert DEADMAN_S - p <= seen["released_t"] - seen["key_t"] <= DEADMAN_S + p
    assert seen["rest_t"] - seen["key_t"] <= STOP_S + p
    assert jog.trip is None and jog.error is None
    reached, tail = safe_state(captured_sim[0])
    assert reached, tail


def test_left_moves_back_toward_the_start(run_cfg, captured_sim, safe_state):
    cfg = run_cfg
    seen: dict[str, float] = {}

    async def script(pilot):
        jog = app.jog
        await _hold(pilot, "l")
        await _until(pilot, "the tip moved toward the end", lambda: _tip_m(cfg, jog) > 2e-3)
        seen["out"] = out = _tip_m(cfg, jog)
        await _hold(pilot, "h")
        await _until(pilot, "the tip moved back", lambda: _tip_m(cfg, jog) < out - 2e-3)
        await pilot.press("q")

    with KeyJog(cfg, backend="sim", pace=True) as jog:
        app = JogApp(jog)
        _run(app, script)
    assert safe_state(captured_sim[0])[0]


def test_e_stops_into_the_safe_state(run_cfg, captured_sim, safe_state):
    async def script(pilot):
        jog = app.jog
        await _hold(pilot, "right", repeats=3)
        await pilot.press("e")
        await _until(pilot, "the loop ended", jog.done.is_set)
        # the drives' last frames, while the screen is still up: zero torque, brakes on, disabled
        reached, tail = safe_state(captured_sim[0])
        assert reached, tail
        await pilot.pause(0.2)  # two redraws at REFRESH_S
        assert "STOPPED" in app.text() and "operator" in app.text()
        await pilot.press("q")

    with KeyJog(run_cfg, backend="sim", pace=True) as jog:
        app = JogApp(jog)
        _run(app, script)
    assert jog.trip is not None and jog.trip.check == "operator_estop"
    assert safe_state(captured_sim[0])[0]


class _Broken(JogApp):
    BINDINGS = [*JogApp.BINDINGS, ("x", "broken", "raises")]

    def action_broken(self) -> None:
        raise ZeroDivisionError("a bug in the screen")


def test_an_exception_in_the_ui_ends_in_the_safe_state(run_cfg, captured_sim, safe_state):
    async def script(pilot):
        await _hold(pilot, "right", repeats=3)
        await pilot.press("x")

    with pytest.raises(ZeroDivisionError, match="a bug in the screen"), \
            KeyJog(run_cfg, backend="sim", pace=True) as jog:
        _run(_Broken(jog), script)
    assert safe_state(captured_sim[0])[0]


def test_a_failed_loop_ends_the_screen_and_its_error_is_raised(run_cfg):
    """The loop's own failure (here its bus closed under it) is not swallowed on its thread: the screen
    ends and leaving KeyJog raises it."""

    async def script(pilot):
        jog = app.jog
        jog._opened.backend.transport.close()  # the bus gone, as a cable pulled from the host's adapter
        await _until(pilot, "the loop ended", jog.done.is_set)
        await _until(pilot, "the screen ended", lambda: not app.is_running)

    with pytest.raises(RigError, match="bus is shut down") as failed:
        with KeyJog(run_cfg, backend="sim", pace=True) as jog:
            app = JogApp(jog)
            _run(app, script)
    assert failed.value is jog.error and app.return_code == 1, failed.value

"""`rig jog` by the keys: a Textual screen over rig.experiment.jog.KeyJog's control loop.

The loop runs on its own thread at the rig's rate; this app only presses keys into it and shows what it
last measured a few times a second: q (deg), the tip along the rule (mm from the start mark) and the
wrench. Hold → or l to move toward the end mark, ← or h toward the start; the motion stops within
0.2 s of the last key repeat (rig.experiment.jog_motion). `e` e-stops (the supervisor trips, the drives
end braked and disabled), `q` quits (the same safe state). A loop that fails ends the app; the caller's
`with KeyJog` raises its error.
"""

from __future__ import annotations

import math

from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.widgets import Footer, Header, Static

from rig.experiment.jog import KeyJog
from rig.model.rule_pose import along, where_is
from rig.sensor.equations import WRENCH_AXES

REFRESH_S = 0.1  # s: the numbers follow a held key at 10 Hz; the loop is not slowed by the screen


def jog_text(jog: KeyJog) -> str:
    """The screen's text: what the loop last measured, and how it stands."""
    s = jog.shown
    end_mm = along(jog.cfg, "end") * 1e3
    if s is None:
        lines = ["waiting for the first cycle"]
    else:
        names = [j.name for j in jog.cfg.joints]
        q = "  ".join(f"{n} {math.degrees(v):+8.3f}" for n, v in zip(names, s.q, strict=True))
        if all(map(math.isfinite, s.q)):
            at = f"{where_is(jog.cfg, s.q)[0] * 1e3:8.1f} mm"
        else:
            at = "     n/a"
        wrench = "  ".join(f"{a} {v:+7.3f}" for a, v in zip(WRENCH_AXES, s.wrench, strict=True))
        move = "still" if s.target == 0.0 and s.dq1d == 0.0 else f"q1 rate {s.dq1d:+.3f} rad/s"
        lines = [f"cycle {s.cycle}  t {s.t:.3f} s  {move}",
                 f"q (deg)    {q}",
                 f"tip        {at} along the rule (start 0, end {end_mm:.1f})",
                 f"wrench     {wrench}  (N, N·m)"]
    if jog.trip is not None:
        lines.append(f"STOPPED: {jog.trip.line()}; drives disabled, brakes on; q quits")
    elif jog.error is not None:
        lines.append(f"LOOP FAILED: {type(jog.error).__name__}: {jog.error}")
    elif jog.done.is_set():
        lines.append("stopped; drives disabled, brakes on")
    else:
        lines.append("hold → / l toward the end, ← / h toward the start; e e-stop, q quit")
    return "\n".join(lines)


class JogApp(App):
    """The keys into the loop, its numbers onto the screen."""

    TITLE = "rig jog"
    CSS = "Static { padding: 0 1; }"
    BINDINGS = [
        Binding("right,l", "jog(1)", "toward the end"),
        Binding("left,h", "jog(-1)", "toward the start"),
        Binding("e", "estop", "e-stop"),
        Binding("q", "quit", "quit"),
    ]

    def __init__(self, jog: KeyJog, *, refresh_s: float = REFRESH_S) -> None:
        super().__init__()
        self.jog = jog
        self.refresh_s = refresh_s

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static(jog_text(self.jog), id="jog")
        yield Footer()

    def on_mount(self) -> None:
        self.set_interval(self.refresh_s, self.tick)

    def tick(self) -> None:
        self.query_one("#jog", Static).update(self.text())
        if self.jog.error is not None:
            self.exit(return_code=1)  # the caller's `with KeyJog` raises it, after the safe state

    def text(self) -> str:
        return jog_text(self.jog)

    def action_jog(self, direction: int) -> None:
        self.jog.key(direction)

    def action_estop(self) -> None:
        self.jog.estop()

"""`rig monitor`: the Textual dashboard beside a run, and the listen-only bus view.

The app polls its source on a timer (a few times a second) in its own process; the run it watches is
not told and not slowed. `e` sends the operator e-stop: SIGUSR1 to the pid the run wrote into its
meta.yaml, the same path as `kill -USR1 <pid>` (rig.safety.operator).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable

from rich.console import RenderableType
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import Footer, Header, Static

from . import view
from .busstats import BusStats
from .source import RunSource

REFRESH_S = 0.25  # the screen is for a person: four redraws a second is plenty


class Panel(Static):
    """A Static that keeps what it shows, so the plain text can be asked for (tests, tmux)."""

    def __init__(self, draw: Callable[[], RenderableType], **kwargs: object) -> None:
        super().__init__("", **kwargs)  # type: ignore[arg-type]
        self._draw = draw
        self.shown: RenderableType = ""

    def redraw(self) -> None:
        self.shown = self._draw()
        self.update(self.shown)

    def text(self, width: int = 120) -> str:
        return view.plain(self.shown, width)


class MonitorApp(App):
    """The run dashboard."""

    TITLE = "rig monitor"
    CSS = """
    Panel { height: auto; padding: 0 1; }
    Horizontal { height: auto; }
    Horizontal > Panel { width: 1fr; }
    """
    BINDINGS = [Binding("e", "estop", "e-stop the run (SIGUSR1)"), Binding("q", "quit", "quit")]

    def __init__(self, source: RunSource, *, refresh_s: float = REFRESH_S) -> None:
        super().__init__()
        self.source = source
        self.refresh_s = refresh_s
        self.estop_sent: str | None = None  # the last e-stop message, for the operator and the tests
        self.sub_title = str(source.path)

    def compose(self) -> ComposeResult:
        s = self.source
        yield Header()
        yield Panel(lambda: view.loop_panel(s), id="loop")
        with Horizontal():
            yield Panel(lambda: view.joints_panel(s), id="joints")
            yield Panel(lambda: view.wrench_panel(s), id="wrench")
        with Horizontal():
            yield Panel(lambda: view.plots_panel(s), id="plots")
            yield Panel(lambda: view.nodes_panel(s), id="nodes")
        yield Footer()

    def on_mount(self) -> None:
        self.tick()
        self.set_interval(self.refresh_s, self.tick)

    def tick(self) -> None:
        self.source.poll()
        for panel in self.query(Panel):
            panel.redraw()

    def panel_text(self, name: str, width: int = 120) -> str:
        return self.query_one(f"#{name}", Panel).text(width)

    def action_estop(self) -> None:
        pid = self.source.pid
        if pid is None:
            msg = "e-stop unavailable: the run's meta.yaml names no pid; use the run's terminal (e + Enter)"
            severity = "error"
        else:
            try:
                os.kill(pid, signal.SIGUSR1)
                msg, severity = f"e-stop sent: SIGUSR1 to pid {pid}", "warning"
            except ProcessLookupError:
                msg, severity = f"e-stop not sent: process {pid} is gone", "error"
            except PermissionError:
                msg, severity = f"e-stop not sent: no permission to signal pid {pid}", "error"
        self.estop_sent = msg
        self.notify(msg, severity=severity, timeout=10)


class BusMonitorApp(App):
    """`rig monitor --bus`: frames from a listen-only python-can bus, decoded with the catalogue."""

    TITLE = "rig monitor --bus"
    BINDINGS = [Binding("q", "quit", "quit")]

    def __init__(self, bus, stats: BusStats, title: str, *, refresh_s: float = REFRESH_S) -> None:
        super().__init__()
        self.bus = bus
        self.stats = stats
        self.refresh_s = refresh_s
        self.sub_title = title

    def compose(self) -> ComposeResult:
        yield Header()
        yield Panel(lambda: view.bus_panel(self.stats, self.sub_title), id="bus")
        yield Footer()

    def on_mount(self) -> None:
        self.set_interval(self.refresh_s, self.tick)

    def tick(self) -> None:
        drain(self.bus, self.stats)
        self.query_one("#bus", Panel).redraw()

    def panel_text(self, name: str, width: int = 120) -> str:
        return self.query_one(f"#{name}", Panel).text(width)


def drain(bus, stats: BusStats, limit: int = 100_000) -> int:
    """Every frame waiting on the bus (none waited for), into the stats."""
    n = 0
    while n < limit:
        msg = bus.recv(timeout=0)
        if msg is None:
            break
        stats.feed(msg.timestamp, msg.arbitration_id, bytes(msg.data), is_error=msg.is_error_frame,
                   is_rx=msg.is_rx)
        n += 1
    return n

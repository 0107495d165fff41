"""A live Foxglove WebSocket server beside the loop, on the channels of the MCAP export (rig.export.channels).

The loop calls on_row once per cycle. It must never wait on a viewer, so the publisher is decimated and
spread out: each topic goes out once every `every` cycles (25 Hz at 1 kHz by default: 14 points a period
of the fastest disturbance, 1.8 Hz), each in its own slot of that period; the next slot carries the URDF
(about once a second, while someone subscribes to it) and the next FRAME_SLOTS slots one queued CAN frame
each (the newest: the live view is a sample of the traffic, 200 frames/s by default; the MCAP export has
all of it), so no cycle builds more than one message. With no client subscribed a cycle costs a counter
and a compare; whether a topic has a subscriber is the SDK's has_sinks(), asked only in that topic's slot.
The server is the Foxglove SDK's (Rust, its own threads): log() hands the bytes over and returns.

Log times are the run's own time t, as in the MCAP export. A connection that is not a Foxglove client
(a port scanner, a browser on the wrong URL) fails its handshake: the SDK logs each one; here they are
counted (`failed_handshakes`) and the run says how many once, at its end.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from rig.errors import RigError

DEFAULT_HOST = "127.0.0.1"  # loopback only, unless another interface is named
DEFAULT_PORT = 8765
CAN_TOPIC = "/can/frames"
_JSON_BOOL = ("false", "true")
FRAME_SLOTS = 8  # CAN frames sent per period (of `every` cycles)
FRAME_QUEUE = 64  # CAN frames waiting for a free slot; a full queue drops its oldest (counted)
ROBOT_PERIODS = 25  # the URDF again every this many periods (1 s at 25 Hz) for a client that joined late
_SERVER_LOGGER = "foxglove.websocket.server"  # where the SDK logs a dropped client
# The SDK sends from its own threads and offers no flush: stopping the server right after the stop's log
# dropped it on a loaded machine (3 runs in 4). Its subscribers get this long to receive it first.
STOP_GRACE_S = 0.5


class _HandshakeCounter(logging.Filter):
    """Counts the SDK's "handshake failed" records and keeps them off the terminal; others pass."""

    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def filter(self, record: logging.LogRecord) -> bool:
        if "handshake failed" in record.getMessage():
            self.count += 1
            return False
        return True


def parse_address(text: str | None) -> tuple[str, int]:
    """HOST:PORT, :PORT, HOST or None -> (host, port), loopback and 8765 by default."""
    if not text:
        return DEFAULT_HOST, DEFAULT_PORT
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, str(DEFAULT_PORT)
    try:
        number = int(port)
    except ValueError:
        raise RigError(f"--foxglove {text!r}: the port {port!r} is not a number (expected HOST:PORT)") \
            from None
    if not 0 <= number <= 65535:
        raise RigError(f"--foxglove {text!r}: port {number} is outside 0..65535")
    return host or DEFAULT_HOST, number


class FoxglovePublisher:
    """A Foxglove server publishing the run's rows (and optionally its CAN frames) while it goes.

    `geometry` (rig.export.scene.ArmGeometry) adds /tf and /scene, `urdf` the arm's URDF on
    /robot_description, `simulated` the true state. With `hold`, close() (the runner's, at the loop's end)
    leaves the server up until finish(), which first logs the stop: the CLI's way of sending it."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, columns: Sequence = (), *,
                 joint_names: Sequence[str] = (), link_lengths: Sequence[float] = (), rate_hz: float = 1000.0,
                 publish_hz: float = 25.0, geometry: Any = None, urdf: str | None = None,
                 simulated: bool = False, hold: bool = False) -> None:
        try:
            import foxglove

            from rig.export.channels import RunChannels
            from rig.export.scene import ArmGeometry
            from rig.export.topics import RowTopics
        except ImportError as exc:
            raise RigError(f"--foxglove needs the monitor extra (pip install -e '.[monitor]'): {exc}") \
                from None
        self._handshakes = _HandshakeCounter()
        logging.getLogger(_SERVER_LOGGER).addFilter(self._handshakes)
        self._ctx = foxglove.Context()
        try:
            self._server = foxglove.start_server(name="uarm-rig", host=host, port=port, context=self._ctx)
        except Exception as exc:  # the SDK raises RuntimeError/OSError-like errors for a taken port
            logging.getLogger(_SERVER_LOGGER).removeFilter(self._handshakes)
            raise RigError(f"cannot start the Foxglove server on {host}:{port}: {exc}") from None
        self.host, self.port = host, self._server.port
        if geometry is None and link_lengths:
            geometry = ArmGeometry(tuple(joint_names), tuple(float(v) for v in link_lengths), None)
        # columns: names, or the record's Column objects (their .name), in the order on_row's values come
        names = [getattr(c, "name", c) for c in columns]
        self._i_t = names.index("t") if "t" in names else None
        self._period_ns = int(round(1e9 / rate_hz))
        self._channels = RunChannels(self._ctx, RowTopics(names, joint_names, geometry, simulated), urdf)
        self._rows = self._channels.rows
        self._can = self._channels.can
        self._frames: deque = deque(maxlen=FRAME_QUEUE)
        self._want_frames = False
        self._robot_slot = len(self._rows)
        slots = self._robot_slot + 1 + FRAME_SLOTS  # the row topics, the URDF, then the CAN frames
        self.every = max(slots, int(round(rate_hz / publish_hz)))
        self._first_frame_slot, self._last_frame_slot = self._robot_slot + 1, slots - 1
        self._k = 0
        self._periods = 0
        self._robot_sent_at: int | None = None  # the period the URDF last went out
        self._ns = 0  # the run time of the latest row
        self._origin: float | None = None  # t of the first row when negative (an approach came first), else 0
        self._rows_seen = 0
        self.sent = 0
        self.dropped_frames = 0
        self._hold = hold
        self._closed = False

    @property
    def failed_handshakes(self) -> int:
        """Connections dropped because they did not speak the Foxglove WebSocket protocol."""
        return self._handshakes.count

    def on_row(self, values: Sequence[float]) -> None:
        """Once per cycle, with the record's row; at most one topic is built in any one cycle."""
        k = self._k
        self._rows_seen += 1
        if self._origin is None and self._i_t is not None and values[self._i_t] == values[self._i_t]:
            self._origin = min(0.0, values[self._i_t])  # log times cannot be negative: an approach's rows
            # (t < 0) count from the first one, whether or not anyone was subscribed to it
        if k + 1 < self.every:
            self._k = k + 1
        else:
            self._k = 0
            self._periods += 1
        if k < len(self._rows):
            ch, topic = self._rows[k]
            if ch.has_sinks():
                ns = self._time(values)
                self._channels.emit(ch, topic, values, ns)
                self.sent += 1
        elif k == self._robot_slot:
            robot = self._channels.robot
            if robot is not None and robot.has_sinks() and (
                    self._robot_sent_at is None or self._periods - self._robot_sent_at >= ROBOT_PERIODS):
                self._channels.log_robot(self._time(values))
                self._robot_sent_at = self._periods
                self.sent += 1
            elif robot is not None and not robot.has_sinks():
                self._robot_sent_at = None  # the next subscriber gets it at once
        elif k <= self._last_frame_slot:
            if k == self._first_frame_slot:
                self._want_frames = self._can.has_sinks()
                if not self._want_frames:
                    self._frames.clear()  # the last subscriber left: nothing queued goes stale
            if self._frames:
                self._send_frame()

    def _time(self, values: Sequence[float]) -> int:
        """The row's run time t in ns (a row without t: its cycle count times the period)."""
        t = values[self._i_t] if self._i_t is not None else float("nan")
        if t == t:
            self._ns = int(round((t - (self._origin or 0.0)) * 1e9))
        else:
            self._ns = (self._rows_seen - 1) * self._period_ns
        return self._ns

    def on_frame(self, msg) -> None:
        """A CAN frame the loop saw (a python-can Message); queued only while someone subscribes."""
        if self._want_frames:
            if len(self._frames) == self._frames.maxlen:
                self.dropped_frames += 1
            self._frames.append((msg.timestamp, msg.arbitration_id, bytes(msg.data), msg.is_rx,
                                 msg.is_error_frame))

    def _send_frame(self) -> None:
        ts, fid, data, rx, err = self._frames.pop()  # the newest: a live view wants what is on the bus now
        ns, bus = self._ns, int(ts * 1e9)
        # The JSON of a frame written directly: ints and flags only, a third of json.dumps's cost per slot.
        text = (f'{{"timestamp":{{"sec":{ns // 1_000_000_000},"nsec":{ns % 1_000_000_000}}},"id":{fid},'
                f'"dlc":{len(data)},"data":[{",".join(map(str, data))}],"is_rx":{_JSON_BOOL[bool(rx)]},'
                f'"is_error":{_JSON_BOOL[bool(err)]},'
                f'"bus_time":{{"sec":{bus // 1_000_000_000},"nsec":{bus % 1_000_000_000}}}}}')
        self._can.log(text.encode(), log_time=ns)
        self.sent += 1

    def log_stop(self, ok: bool, message: str) -> None:
        """The supervisor's stop as a foxglove.Log at the last row's time (info, or fatal for a trip)."""
        from rig.export.topics import LOG_FATAL, LOG_INFO

        if not self._closed:
            self._channels.log_event(self._ns, LOG_INFO if ok else LOG_FATAL, message)
            self.sent += 1

    def close(self) -> None:
        """Stop the server (held open for finish() with `hold`); a second call does nothing."""
        if self._hold:
            return
        self._shutdown()

    def finish(self, stop: Any = None) -> None:
        """Log the stop (a StopReason) if given, then stop the server."""
        if stop is not None:
            self.log_stop(bool(stop.ok), stop.line())
            if not self._closed and self._channels.events.has_sinks():
                time.sleep(STOP_GRACE_S)
        self._shutdown()

    def _shutdown(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._channels.close()
        self._server.stop()
        logging.getLogger(_SERVER_LOGGER).removeFilter(self._handshakes)

    def __enter__(self) -> FoxglovePublisher:
        return self

    def __exit__(self, *exc: object) -> None:
        self._shutdown()

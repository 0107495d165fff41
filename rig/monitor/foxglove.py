"""A live Foxglove WebSocket server beside the loop, on the topics of the MCAP export.

The loop calls on_row once per cycle. It must never wait on a viewer, so the publisher is decimated and
spread out: each topic goes out once every `every` cycles (25 Hz at 1 kHz by default: 14 points a period
of the fastest disturbance, 1.8 Hz), each in its own slot of that period, and the next FRAME_SLOTS slots
carry one queued CAN frame each (the newest: the live view is a sample of the traffic, 200 frames/s by
default; the MCAP export has all of it), so no cycle builds more than one message. With no client
subscribed a cycle costs a counter and a compare; whether a topic has a subscriber is the SDK's
has_sinks(), asked only in that topic's slot. The server is the Foxglove SDK's (Rust, its own threads):
log() hands the bytes over and returns.
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Sequence

from rig.errors import RigError
from rig.export.topics import CAN_SCHEMA, RowTopics, with_stamp

DEFAULT_HOST = "127.0.0.1"  # loopback only, unless another interface is named
DEFAULT_PORT = 8765
CAN_TOPIC = "/can/frames"
_JSON_BOOL = ("false", "true")
FRAME_SLOTS = 8  # CAN frames sent per period (of `every` cycles)
FRAME_QUEUE = 64  # CAN frames waiting for a free slot; a full queue drops its oldest (counted)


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
    """A Foxglove server publishing the run's rows (and optionally its CAN frames) while it goes."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, columns: Sequence = (), *,
                 joint_names: Sequence[str] = (), link_lengths: Sequence[float] = (), rate_hz: float = 1000.0,
                 publish_hz: float = 25.0) -> None:
        try:
            import foxglove
        except ImportError as exc:
            raise RigError(f"--foxglove needs the monitor extra (pip install -e '.[monitor]'): {exc}") \
                from None
        self._ctx = foxglove.Context()
        try:
            self._server = foxglove.start_server(name="uarm-rig", host=host, port=port, context=self._ctx)
        except Exception as exc:  # the SDK raises RuntimeError/OSError-like errors for a taken port
            raise RigError(f"cannot start the Foxglove server on {host}:{port}: {exc}") from None
        self.host, self.port = host, self._server.port
        # columns: names, or the record's Column objects (their .name), in the order on_row's values come
        topics = RowTopics([getattr(c, "name", c) for c in columns], joint_names, link_lengths)

        def channel(name: str, schema_name: str, schema: dict) -> foxglove.Channel:
            return foxglove.Channel(name, schema=foxglove.Schema(name=schema_name, encoding="jsonschema",
                                                                 data=json.dumps(schema).encode()),
                                    message_encoding="json", context=self._ctx)

        self._rows = [(channel(t.name, t.schema_name, t.schema), t) for t in topics.topics]
        self._can = channel(CAN_TOPIC, "uarm.CanFrame", CAN_SCHEMA)
        self._frames: deque = deque(maxlen=FRAME_QUEUE)
        self._want_frames = False
        slots = len(self._rows) + FRAME_SLOTS  # the row topics, then the CAN frames
        self.every = max(slots, int(round(rate_hz / publish_hz)))
        self._last_frame_slot = slots - 1
        self._k = 0
        self.sent = 0
        self.dropped_frames = 0
        self._closed = False

    def on_row(self, values: Sequence[float]) -> None:
        """Once per cycle, with the record's row; at most one topic is built in any one cycle."""
        k = self._k
        self._k = k + 1 if k + 1 < self.every else 0
        if k < len(self._rows):
            ch, topic = self._rows[k]
            if ch.has_sinks():
                now = time.time_ns()
                ch.log(json.dumps(with_stamp(topic, topic.build(values), now)).encode(), log_time=now)
                self.sent += 1
        elif k <= self._last_frame_slot:
            if k == len(self._rows):
                self._want_frames = self._can.has_sinks()
                if not self._want_frames:
                    self._frames.clear()  # the last subscriber left: nothing queued goes stale
            if self._frames:
                self._send_frame()

    def on_frame(self, msg) -> None:
        """A CAN frame the loop saw (a python-can Message); queued only while someone subscribes."""
        if self._want_frames:
            if len(self._frames) == self._frames.maxlen:
                self.dropped_frames += 1
            self._frames.append((msg.timestamp, msg.arbitration_id, bytes(msg.data), msg.is_rx,
                                 msg.is_error_frame))

    def _send_frame(self) -> None:
        ts, fid, data, rx, err = self._frames.pop()  # the newest: a live view wants what is on the bus now
        ns = int(ts * 1e9)
        # The JSON of a frame written directly: ints and flags only, a third of json.dumps's cost per slot.
        text = (f'{{"timestamp":{{"sec":{ns // 1_000_000_000},"nsec":{ns % 1_000_000_000}}},"id":{fid},'
                f'"dlc":{len(data)},"data":[{",".join(map(str, data))}],"is_rx":{_JSON_BOOL[bool(rx)]},'
                f'"is_error":{_JSON_BOOL[bool(err)]}}}')
        self._can.log(text.encode(), log_time=ns)
        self.sent += 1

    def close(self) -> None:
        """Stop the server; a second call (the runner's, then the CLI's) does nothing."""
        if self._closed:
            return
        self._closed = True
        for ch, _ in self._rows:
            ch.close()
        self._can.close()
        self._server.stop()

    def __enter__(self) -> FoxglovePublisher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""The run's topics as Foxglove SDK channels in one context: the MCAP export and the live server both log
through this, so a file and a live view carry the same channels, schemas and messages.

A context's sink decides where messages go: an MCAP writer (rig.export.mcap) or the WebSocket server
(rig.monitor.foxglove). Standard topics use the SDK's typed channels (protobuf, the schema with them);
the loop's own numbers go as JSON under their JSON schema (rig.export.topics).
"""

from __future__ import annotations

import json
from typing import Any

import foxglove
from foxglove import channels as fc

from . import scene
from .topics import CAN_SCHEMA, ROBOT_DESCRIPTION, STRING_SCHEMA, RowTopics, Topic

CAN_TOPIC = "/can/frames"
EVENTS_TOPIC = "/supervisor/events"


def json_channel(ctx: foxglove.Context, topic: str, schema: dict[str, Any]) -> foxglove.Channel:
    return foxglove.Channel(topic, schema=foxglove.Schema(name=schema["title"], encoding="jsonschema",
                                                          data=json.dumps(schema).encode()),
                            message_encoding="json", context=ctx)


class RunChannels:
    """Every channel of a run in the context `ctx`; `rows[i]` is (channel, topic) of topics.topics[i]."""

    def __init__(self, ctx: foxglove.Context, topics: RowTopics, urdf: str | None = None) -> None:
        self.topics = topics
        self.rows = [(t.channel(t.name, context=ctx) if t.channel is not None
                      else json_channel(ctx, t.name, t.schema or {}), t) for t in topics.topics]
        self.can = json_channel(ctx, CAN_TOPIC, CAN_SCHEMA)
        self.events = fc.LogChannel(EVENTS_TOPIC, context=ctx)
        self.urdf = urdf
        self.robot = json_channel(ctx, ROBOT_DESCRIPTION, STRING_SCHEMA) if urdf is not None else None

    @staticmethod
    def emit(channel: Any, topic: Topic, values: Any, ns: int) -> None:
        """Log topic's message of this row on its channel at log time ns."""
        msg = topic.build(values, ns)
        if topic.channel is None:
            channel.log(json.dumps(msg, allow_nan=False).encode(), log_time=ns)
        else:
            channel.log(msg, log_time=ns)

    def log_row(self, values: Any, ns: int) -> None:
        for ch, topic in self.rows:
            self.emit(ch, topic, values, ns)

    def log_robot(self, ns: int) -> bool:
        """The URDF on /robot_description (for the 3D panel's URDF layer); False when there is none."""
        if self.robot is None:
            return False
        self.robot.log(json.dumps({"data": self.urdf}).encode(), log_time=ns)
        return True

    def log_event(self, ns: int, level: int, message: str, file: str = "") -> None:
        self.events.log(scene.log(ns, level, message, file=file), log_time=ns)

    def close(self) -> None:
        for ch, _ in self.rows:
            ch.close()
        for ch in (self.can, self.events, self.robot):
            if ch is not None:
                ch.close()

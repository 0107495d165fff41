"""A run folder as one MCAP file: the samples on named topics, the raw CAN frames, the supervisor's stop.

Foxglove, and any MCAP reader, opens it without a converter. Every message is JSON with a JSON schema
(rig.export.topics); the stop is a foxglove.Log. Timestamps come from the run: bus frames carry their
bus.log time, and sample k is stamped with the time of cycle k's SYNC frame in bus.log (the loop sends
one SYNC per cycle), so samples and frames line up on one axis; a folder without that trace stamps the
samples at the run's start (meta.yaml `created`) plus their `t`.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import numpy as np
import yaml

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import decode
from firmware_protocol.errors import ProtocolError
from rig.errors import RigError
from rig.runlog import RunFolder, read_samples

from .topics import CAN_SCHEMA, LOG_SCHEMA, TF_SCHEMA, RowTopics, stamp, stop_log, with_stamp

RECORD = "samples.bin"
CAN_TOPIC = "/can/frames"
EVENTS_TOPIC = "/supervisor/events"
SYNC_ID = CATALOGUE.frame_id("SYNC")


@dataclass
class McapSummary:
    path: Path
    messages: dict[str, int] = field(default_factory=dict)  # per topic

    def line(self) -> str:
        parts = ", ".join(f"{t} {n}" for t, n in self.messages.items())
        return f"{self.path}: {sum(self.messages.values())} messages ({parts})"


def _samples(folder: Path) -> tuple[list[str], np.ndarray]:
    """(column names, rows) from samples.bin when the run wrote one, else samples.csv."""
    if (folder / RECORD).is_file():
        from rig.runlog.record import read_record

        rec = read_record(folder / RECORD)
        return list(rec.names), rec.data
    if (folder / RunFolder.SAMPLES).is_file():
        cols = read_samples(folder / RunFolder.SAMPLES)
        names = list(cols)
        return names, np.column_stack([cols[n] for n in names]) if names else np.empty((0, 0))
    raise RigError(f"{folder} is not a run folder: neither {RECORD} nor {RunFolder.SAMPLES} is there")


def _frames(folder: Path) -> list[can.Message]:
    path = folder / RunFolder.TRACE
    if not path.is_file():
        return []
    try:
        return list(can.LogReader(path))
    except (ValueError, IndexError) as exc:  # python-can's candump parser on a malformed line
        raise RigError(f"{path}: not a candump -L trace: {exc}") from None


def _signals(msg: can.Message) -> tuple[str, int | None, dict[str, Any]]:
    if msg.is_error_frame:
        return "", None, {}
    try:
        spec, node = CATALOGUE.lookup(msg.arbitration_id)
        decoded = decode(msg.arbitration_id, bytes(msg.data))
    except ProtocolError:
        return "", None, {}
    fields = {k: (v.name.lower() if hasattr(v, "name") else v) for k, v in decoded._asdict().items()}
    return spec.name, node if spec.node_addressed else None, fields


def _start_ns(meta: dict[str, Any]) -> int:
    created = meta.get("created")
    try:
        when = created if isinstance(created, _dt.datetime) else _dt.datetime.fromisoformat(str(created))
        return int(when.timestamp() * 1e9)
    except (TypeError, ValueError):
        return 0


def _records(folder: Path) -> Iterator[tuple[str, int, dict[str, Any]]]:
    """(topic, log time ns, message) for everything in the folder, not yet in time order."""
    meta_path = folder / RunFolder.META
    meta = yaml.safe_load(meta_path.read_text(encoding="utf-8")) if meta_path.is_file() else {}
    meta = meta if isinstance(meta, dict) else {}
    config = meta.get("config") or {}
    joints = [j.get("name", "") for j in config.get("joints", []) if isinstance(j, dict)]
    lengths = [lk.get("length") for lk in (config.get("arm") or {}).get("links", []) if isinstance(lk, dict)]
    names, data = _samples(folder)
    frames = _frames(folder)
    syncs = [int(round(m.timestamp * 1e9)) for m in frames
             if not m.is_error_frame and m.arbitration_id == SYNC_ID and not m.is_rx]
    start = syncs[0] if syncs else _start_ns(meta)
    topics = RowTopics(names, joints, lengths if None not in lengths else ())
    i_cycle, i_t = topics.fields.at("cycle"), topics.fields.at("t")
    stamps: list[int] = []
    for k, row in enumerate(data):
        cycle = int(row[i_cycle]) if i_cycle is not None else k
        if 0 <= cycle < len(syncs):
            ns = syncs[cycle]
        else:
            t = float(row[i_t]) if i_t is not None and math.isfinite(row[i_t]) else 0.0
            ns = start + int(round(t * 1e9))
        stamps.append(ns)
        values = row.tolist()
        for topic in topics.topics:
            yield topic.name, ns, with_stamp(topic, topic.build(values), ns)
    for m in frames:
        ns = int(round(m.timestamp * 1e9))
        name, node, fields_ = _signals(m)
        yield CAN_TOPIC, ns, {
            "timestamp": stamp(ns), "id": m.arbitration_id, "dlc": m.dlc, "data": list(m.data),
            "is_rx": bool(m.is_rx), "is_error": bool(m.is_error_frame), "channel": str(m.channel or ""),
            "message": name, "node": node, "signals": fields_,
        }
    stop_path = folder / RunFolder.STOP
    if stop_path.is_file():
        try:
            stop = json.loads(stop_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise RigError(f"{stop_path}: not JSON: {exc}") from None
        ns = stamps[-1] if stamps else start
        yield EVENTS_TOPIC, ns, stop_log(stop, ns)


def write_mcap(run_dir: str | Path, path: str | Path) -> McapSummary:
    """Write the run folder `run_dir` as the MCAP file `path`; the count of messages per topic."""
    from mcap.writer import CompressionType, Writer

    folder = Path(run_dir)
    if not folder.is_dir():
        raise RigError(f"{folder}: no such run folder")
    records = sorted(_records(folder), key=lambda r: r[1])  # MCAP readers replay in log-time order
    schemas: dict[str, tuple[str, dict[str, Any]]] = {CAN_TOPIC: ("uarm.CanFrame", CAN_SCHEMA),
                                                      EVENTS_TOPIC: ("foxglove.Log", LOG_SCHEMA)}
    names, _ = _samples(folder)
    for topic in RowTopics(names).topics:
        schemas[topic.name] = (topic.schema_name, topic.schema)
    schemas["/tf"] = ("foxglove.FrameTransforms", TF_SCHEMA)
    out = Path(path)
    summary = McapSummary(out)
    try:
        stream = open(out, "wb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise RigError(f"cannot write {out}: {exc.strerror or exc}") from None
    with stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library="uarm-rig rig export")
        channels: dict[str, int] = {}
        for topic in dict.fromkeys(r[0] for r in records):
            schema_name, schema = schemas[topic]
            sid = writer.register_schema(schema_name, "jsonschema", json.dumps(schema).encode())
            channels[topic] = writer.register_channel(topic, "json", sid)
        seq: dict[str, int] = {}
        for topic, ns, msg in records:
            n = seq.get(topic, 0)
            writer.add_message(channels[topic], ns, json.dumps(msg, allow_nan=False).encode(), ns, n)
            seq[topic] = n + 1
        meta_path = folder / RunFolder.META
        if meta_path.is_file():
            meta = yaml.safe_load(meta_path.read_text(encoding="utf-8")) or {}
            writer.add_metadata("run", {k: str(meta[k]) for k in ("created", "controller", "backend", "seed")
                                        if k in meta} | {"folder": folder.name})
        writer.finish()
    summary.messages = seq
    return summary

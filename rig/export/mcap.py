"""A run folder as one MCAP file: the samples on named topics, the raw CAN frames, the stop, the URDF.

Foxglove, and any MCAP reader, opens it without a converter (docs/foxglove.md lists the topics). Log times
are the run's own time: sample k at its `t` (so a 4 s run spans 4 s of the timeline, in lockstep too), and
a bus frame at the run time of its place among the cycles' SYNC frames (the loop sends one SYNC per cycle,
SYNC k at cycle k's t; between two SYNCs a frame is placed in proportion, before the first one as far
before as on the bus, not before 0). The wall-clock start is in the file's `run` metadata. The URDF is
attached (robot.urdf) and published once at t = 0 on /robot_description.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from bisect import bisect_right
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

from .channels import CAN_TOPIC, EVENTS_TOPIC, RunChannels
from .scene import ArmGeometry
from .topics import ROBOT_DESCRIPTION, RowTopics, stamp, stop_level, stop_message
from .urdf import MEDIA_TYPE, URDF_NAME, urdf_xml

RECORD = "samples.bin"
SYNC_ID = CATALOGUE.frame_id("SYNC")
__all__ = ["CAN_TOPIC", "EVENTS_TOPIC", "McapSummary", "write_mcap"]


@dataclass
class McapSummary:
    path: Path
    messages: dict[str, int] = field(default_factory=dict)  # per topic
    urdf: bool = False  # attached and on /robot_description

    def line(self) -> str:
        parts = ", ".join(f"{t} {n}" for t, n in self.messages.items())
        urdf = "; the URDF attached" if self.urdf else "; no URDF (the folder's config does not load)"
        return f"{self.path}: {sum(self.messages.values())} messages ({parts}){urdf}"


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


def _created_ns(meta: dict[str, Any]) -> int:
    created = meta.get("created")
    try:
        when = created if isinstance(created, _dt.datetime) else _dt.datetime.fromisoformat(str(created))
        return int(when.timestamp() * 1e9)
    except (TypeError, ValueError):
        return 0


def _row_times(names: list[str], data: np.ndarray, rate_hz: float) -> list[int]:
    """Each row's log time: its t in ns, from the first row's t when that is negative (an approach to the
    start came before t = 0; log times cannot be negative); a row without a finite t is one period after
    the one before."""
    i_t = names.index("t") if "t" in names else None
    period = int(round(1e9 / rate_hz))
    times = [float(row[i_t]) if i_t is not None else math.nan for row in data]
    origin = min(0.0, next((t for t in times if math.isfinite(t)), 0.0))
    out: list[int] = []
    for k, t in enumerate(times):
        out.append(int(round((t - origin) * 1e9)) if math.isfinite(t) else (out[-1] + period if out else
                                                                                k * period))
    return out


class _BusToRun:
    """Bus time (ns) -> the run's time (ns), through the SYNC frames' places (see the module's docstring)."""

    def __init__(self, syncs: list[int], cycle_ns: list[int], period: int) -> None:
        self.bus = syncs
        last = cycle_ns[-1] if cycle_ns else 0
        # SYNC k belongs to cycle k; a SYNC beyond the rows (the cycle that tripped) a period on
        self.run = [cycle_ns[k] if k < len(cycle_ns) else last + (k - len(cycle_ns) + 1) * period
                    for k in range(len(syncs))]

    def __call__(self, bus_ns: int) -> int:
        bus, run = self.bus, self.run
        if not bus:
            return 0
        i = bisect_right(bus, bus_ns) - 1
        if i < 0:
            return max(0, run[0] - (bus[0] - bus_ns))
        if i + 1 < len(bus) and bus[i + 1] > bus[i]:
            return run[i] + (run[i + 1] - run[i]) * (bus_ns - bus[i]) // (bus[i + 1] - bus[i])
        return run[i] + (bus_ns - bus[i])


def _config(meta: dict[str, Any]):
    """The run's RigConfig from meta.yaml, or None when it does not load (another version's folder)."""
    from rig.loading import config_from_dict

    try:
        return config_from_dict(meta.get("config"), "meta.yaml config")
    except Exception:  # noqa: BLE001 - any refusal: the export goes on without the geometry
        return None


def _can_message(m: can.Message, ns: int) -> dict[str, Any]:
    name, node, fields_ = _signals(m)
    return {"timestamp": stamp(ns), "id": m.arbitration_id, "dlc": m.dlc, "data": list(m.data),
            "is_rx": bool(m.is_rx), "is_error": bool(m.is_error_frame), "channel": str(m.channel or ""),
            "message": name, "node": node, "signals": fields_,
            "bus_time": stamp(int(round(m.timestamp * 1e9)))}


def _schedule(folder: Path, meta: dict[str, Any], names: list[str], data: np.ndarray,
              rate_hz: float) -> Iterator[tuple[int, int, str, Any]]:
    """(log time ns, order, kind, payload) of every message; sorted by the caller."""
    row_ns = _row_times(names, data, rate_hz)
    frames = _frames(folder)
    syncs = [int(round(m.timestamp * 1e9)) for m in frames
             if not m.is_error_frame and m.arbitration_id == SYNC_ID and not m.is_rx]
    to_run = _BusToRun(syncs, row_ns, int(round(1e9 / rate_hz)))
    order = 0
    for k, ns in enumerate(row_ns):
        yield ns, order, "row", k
        order += 1
    for m in frames:
        yield to_run(int(round(m.timestamp * 1e9))), order, "can", m
        order += 1
    stop_path = folder / RunFolder.STOP
    if stop_path.is_file():
        try:
            stop = json.loads(stop_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise RigError(f"{stop_path}: not JSON: {exc}") from None
        yield (row_ns[-1] if row_ns else 0), order, "stop", stop


def write_mcap(run_dir: str | Path, path: str | Path) -> McapSummary:
    """Write the run folder `run_dir` as the MCAP file `path`; the count of messages per topic."""
    import foxglove

    folder = Path(run_dir)
    if not folder.is_dir():
        raise RigError(f"{folder}: no such run folder")
    meta_path = folder / RunFolder.META
    meta = yaml.safe_load(meta_path.read_text(encoding="utf-8")) if meta_path.is_file() else {}
    meta = meta if isinstance(meta, dict) else {}
    names, data = _samples(folder)
    cfg = _config(meta)
    rate_hz = cfg.timing.rate_hz if cfg is not None else 1000.0
    urdf_path = folder / URDF_NAME
    urdf = urdf_path.read_text(encoding="utf-8") if urdf_path.is_file() else (urdf_xml(cfg) if cfg else None)
    records = sorted(_schedule(folder, meta, names, data, rate_hz), key=lambda r: (r[0], r[1]))
    out = Path(path)
    ctx = foxglove.Context()
    try:
        writer = foxglove.open_mcap(out, allow_overwrite=True, context=ctx)
    except Exception as exc:  # the SDK's error for a path it cannot create
        raise RigError(f"cannot write {out}: {exc}") from None
    topics = RowTopics(names, [j.name for j in cfg.joints] if cfg else (),
                       ArmGeometry.from_config(cfg) if cfg else None, simulated=meta.get("backend") == "sim")
    channels = RunChannels(ctx, topics, urdf)
    counts: dict[str, int] = {}

    def count(topic: str) -> None:
        counts[topic] = counts.get(topic, 0) + 1

    try:
        created = _created_ns(meta)
        if channels.log_robot(0):
            count(ROBOT_DESCRIPTION)
            writer.attach(log_time=0, create_time=created, name=URDF_NAME, media_type=MEDIA_TYPE,
                          data=urdf.encode())  # type: ignore[union-attr]
        for ns, _, kind, payload in records:
            if kind == "row":
                values = data[payload].tolist()
                for ch, topic in channels.rows:
                    channels.emit(ch, topic, values, ns)
                    count(topic.name)
            elif kind == "can":
                channels.can.log(json.dumps(_can_message(payload, ns)).encode(), log_time=ns)
                count(CAN_TOPIC)
            else:
                channels.log_event(ns, stop_level(payload), stop_message(payload), file=RunFolder.STOP)
                count(EVENTS_TOPIC)
        info = {k: str(meta[k]) for k in ("created", "controller", "backend", "seed") if k in meta}
        time_base = ("log times are the run's own time t (from the first row's t when an approach to the "
                     "start came before t = 0: the experiment's t = 0 is at that offset); created is its "
                     "wall-clock start")
        writer.write_metadata("run", info | {"folder": folder.name, "time": time_base})
    finally:
        channels.close()
        writer.close()
    return McapSummary(out, counts, urdf is not None)

"""µs per cycle of the live Foxglove publisher: on_row (and on_frame x7, a cycle's frames) with no client,
then with one WebSocket client on loopback subscribed to every topic, in one run.

Goals (issue 15): <= 5 µs a cycle with no client, <= 20 µs with one. Each figure is over CYCLES calls
timed one by one (perf_counter_ns): the mean is the cost a cycle pays on average (the loop's budget),
p99 and p99.9 show the slot that builds a message. Calls over 1 ms are counted apart: on this shared
machine they are the process being descheduled, and the mean is shown with and without them.
Needs the monitor extra.
    .venv/bin/python bench/foxglove_live.py
(Not bench/foxglove.py: a script there would shadow the SDK package `foxglove` on sys.path.)
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import can

from rig.experiment.row import columns
from rig.loading import load_config
from rig.monitor.foxglove import FoxglovePublisher

CYCLES = 20_000
COLUMNS = [c.name for c in columns(3)]
ROW = [0.123456789] * len(COLUMNS)
FRAMES = [can.Message(timestamp=time.time(), arbitration_id=i, data=bytes(7)) for i in
          (0x080, 0x100, 0x181, 0x182, 0x183, 0x284, 0x384)]


def timed(pub: FoxglovePublisher, frames: bool) -> list[float]:
    out = []
    clock = time.perf_counter_ns
    for _ in range(CYCLES):
        t0 = clock()
        pub.on_row(ROW)
        if frames:
            for f in FRAMES:
                pub.on_frame(f)
        out.append((clock() - t0) / 1e3)
    return out


PREEMPTED_US = 1000.0  # a call this long was descheduled (2 cores shared): the publisher itself never waits


def summary(label: str, us: list[float]) -> str:
    s = sorted(us)
    kept = [u for u in us if u < PREEMPTED_US]
    return (f"{label:<44} mean {statistics.fmean(kept):6.2f} (all {statistics.fmean(us):7.2f})  "
            f"median {s[len(s) // 2]:5.2f}  p99 {s[int(0.99 * len(s))]:6.2f}  "
            f"p99.9 {s[int(0.999 * len(s))]:7.2f}  calls > 1 ms {len(us) - len(kept)}  µs")


# The client runs in its own process, as Foxglove would: a client thread in this process would take the
# GIL from the loop and be measured as the publisher's cost.
CLIENT = r"""
import json, sys, time
from websockets.sync.client import connect
with connect(sys.argv[1], subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
    channels = []
    while not any(c["topic"] == "/can/frames" for c in channels):  # advertised last
        msg = json.loads(ws.recv(timeout=10))
        if msg.get("op") == "advertise":
            channels += msg["channels"]
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": i + 1, "channelId": c["id"]} for i, c in enumerate(channels)]}))
    print("subscribed", flush=True)
    n, idle = 0, time.monotonic()
    while time.monotonic() - idle < 2.0:  # until the publisher has been quiet for 2 s
        try:
            if isinstance(ws.recv(timeout=0.2), bytes):
                n += 1
                idle = time.monotonic()
        except TimeoutError:
            pass
    print(n, flush=True)
"""


def subscribe_all(port: int) -> subprocess.Popen:
    client = subprocess.Popen([sys.executable, "-c", CLIENT, f"ws://127.0.0.1:{port}"],
                              stdout=subprocess.PIPE, text=True)
    if client.stdout.readline().strip() != "subscribed":
        client.kill()
        raise SystemExit("bench/foxglove_live.py: the WebSocket client did not subscribe")
    time.sleep(0.3)  # the server registers the subscriptions
    return client


def main() -> None:
    from rig.export.scene import ArmGeometry
    from rig.export.urdf import urdf_xml

    cfg = load_config()  # the publisher as rig run --foxglove makes it: names, geometry (/tf, /scene), URDF
    pub = FoxglovePublisher("127.0.0.1", 0, COLUMNS, joint_names=[j.name for j in cfg.joints],
                            geometry=ArmGeometry.from_config(cfg), urdf=urdf_xml(cfg), simulated=True,
                            rate_hz=cfg.timing.rate_hz)
    try:
        print(f"{CYCLES} cycles, {len(COLUMNS)} columns, one topic slot every cycle of {pub.every}")
        print(summary("no client: on_row", timed(pub, False)))
        print(summary("no client: on_row + 7 on_frame", timed(pub, True)))
        client = subscribe_all(pub.port)
        sent0 = pub.sent
        print(summary("one client, all topics: on_row", timed(pub, False)))
        print(summary("one client, all topics: on_row + 7 on_frame", timed(pub, True)))
        out, _ = client.communicate(timeout=30)
        print(f"messages sent {pub.sent - sent0}, received by the client {out.strip()}, "
              f"frames dropped by decimation {pub.dropped_frames}")
    finally:
        pub.close()


if __name__ == "__main__":
    main()

"""rig sim-serve: the simulated rig as a process of its own, behind a pty or a loopback socket.

It prints what to connect to (a `connect:` line, then the host's config: `base:` the served config and
the bus keys, an overlay `rig run --backend rig --config` takes as it is; `--write-config F` writes it to F)
and runs until
SIGINT or SIGTERM, then stops its thread and closes its medium. It binds nothing but ptys and 127.0.0.1.
Its drives fail safe on their own: by default their watchdogs also run on the wall clock, as a real
drive's hardware timer does, so a host that dies leaves them braked and disabled within motor.watchdog_s
(`--watchdog sync` keeps simulated time alone, for comparing media frame for frame).
"""

from __future__ import annotations

import argparse
import gc
import queue
import signal
import threading
from pathlib import Path

from . import args as types

ATTACHMENTS = ("virtual", "slcan", "serial", "socketcand")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--attach", choices=ATTACHMENTS, required=True,
                   help="slcan/serial: a pty; socketcand: 127.0.0.1; virtual: this process only (a demo)")
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--seed", type=types.seed, help="seed of the simulated noise (default: the config's)")
    p.add_argument("--port", type=types.port, default=0,
                   help="socketcand, serial --line tcp: TCP port on 127.0.0.1 (0: any free)")
    p.add_argument("--line", choices=("pty", "tcp"), default="pty",
                   help="serial: a pty (a device node, as a USB adapter; default) or 127.0.0.1 (socket://, "
                        "as a serial-to-Ethernet gateway; no kernel worker thread between the processes)")
    p.add_argument("--realtime", type=types.realtime_priority, metavar="PRIO",
                   help="serve SCHED_FIFO at this priority (1-99), as `chrt -f PRIO` would (a host at 1 kHz "
                        "wants its answers on time), its memory locked once serving; needs root, "
                        "CAP_SYS_NICE and CAP_IPC_LOCK, or rtprio and memlock limits")
    p.add_argument("--cpu", type=types.cpu, metavar="N",
                   help="serve on CPU N only, as `taskset -c N` would")
    p.add_argument("--watchdog", choices=("wall", "sync"), default="wall",
                   help="wall: the drives' watchdogs also run on the wall clock, as hardware timers "
                        "(default); "
                        "sync: on SYNC periods only, simulated time, deterministic for any host's timing")
    p.add_argument("--fresh-per-host", action="store_true",
                   help="make the plant and the nodes anew, at power-up, for each host that connects "
                        "(default: as a real rig, the arm stays where the last host left it)")
    p.add_argument("--stdin-events", action="store_true",
                   help="read simulation events from stdin, one a line: 'power-cycle' (the drives lose "
                        "their counts; boot count +1), 'place start|end|METRES' (the arm moved by hand)")
    p.add_argument("--write-config", type=types.path, metavar="FILE",
                   help="also write the host's config to FILE (base: the served config, plus the bus keys), "
                        "complete before the '# running' line")


def host_config(served: Path, connection: dict) -> str:
    """The host's overlay: the served config as its base (absolute: it holds wherever the file goes) and the
    bus keys of this attachment."""
    import yaml  # here, not at the top: `rig sim-serve --help` needs no YAML

    return (yaml.safe_dump({"base": str(served.resolve())}, sort_keys=False)
            + yaml.safe_dump(connection, sort_keys=False))


def _make(kind: str, cfg, seed: int, port: int, line: str = "pty"):  # noqa: ANN001, ANN202 - imported late
    # The composition point: the rig package reaches sim_backend only here, inside the command.
    if kind == "virtual":
        from sim_backend.attach.virtual import VirtualAttachment

        return VirtualAttachment(cfg, seed=seed)
    if kind == "slcan":
        from sim_backend.attach.slcan import SlcanAttachment

        return SlcanAttachment(cfg, seed=seed)
    if kind == "serial":
        from sim_backend.attach.serial import SerialAttachment

        return SerialAttachment(cfg, seed=seed, line=line, port=port)
    from sim_backend.attach.socketcand import SocketcandAttachment

    return SocketcandAttachment(cfg, seed=seed, port=port)


def _where(sim) -> str:  # noqa: ANN001
    conn = sim.connection()["bus"]
    if conn["kind"] == "serial":
        return conn["serial"]["url"].removeprefix("socket://")
    can = conn["can"]
    if can["interface"] == "socketcand":
        return f"{can['options']['host']}:{can['options']['port']}"
    return str(can["channel"])


def _tell_plant_stops(sim, told: int) -> int:  # noqa: ANN001 - an Attachment, imported late
    """Print each time a host drove the arm off the rule since the `told` first; how many are told now."""
    for event in sim.plant_stops[told:]:  # appended by the attachment's thread only
        told += 1
        print(f"sim-serve: the arm was driven off the rule ({event}); every drive faulted "
              "(overcurrent): torque zero, brake on, disabled; serving on", flush=True)
    return told


def _read_events(events: queue.SimpleQueue) -> None:
    """stdin's lines into `events` (a daemon thread: EOF or the process's end stops it)."""
    import sys

    for line in sys.stdin:
        events.put(line.strip())


def _apply_event(sim, line: str) -> str:  # noqa: ANN001 - an Attachment, imported late
    """One stdin event on the rig; the line to print."""
    from rig.model.constraint import ConstraintError

    words = line.split()
    if words == ["power-cycle"]:
        sim.power_cycle()
        with sim.lock:
            boot = sim.rig.boot_count
        return f"sim-serve: power cycled: every node booted (boot {boot}), the drives count from 0 here"
    if len(words) == 2 and words[0] == "place":
        where: str | float = words[1]
        if where not in ("start", "end"):
            try:
                where = float(words[1])
            except ValueError:
                return f"sim-serve: event {line!r}: place takes start, end or metres along the rule"
        try:
            sim.place(where)
        except ConstraintError as exc:
            return f"sim-serve: event {line!r}: {exc}"
        return f"sim-serve: arm placed at {words[1]} on the rule, at rest"
    return f"sim-serve: event {line!r} not known (power-cycle, place start|end|METRES)"


def run(args: argparse.Namespace) -> int:
    from rig.config import DEFAULT_CONFIG
    from rig.errors import RigError
    from rig.loading import load_config

    cfg = load_config(args.config)
    seed = cfg.seed if args.seed is None else args.seed
    if args.line != "pty" and args.attach != "serial":
        raise SystemExit(f"rig sim-serve: --line {args.line} is for --attach serial only")
    realtime = None
    if args.realtime is not None or args.cpu is not None:
        from rig.realtime import RealtimeRequest, enter_realtime

        realtime = enter_realtime(RealtimeRequest(args.realtime, args.cpu))  # every right, before a pty
    sim = _make(args.attach, cfg, seed, args.port, args.line)
    sim.fresh_per_host = args.fresh_per_host
    events: queue.SimpleQueue = queue.SimpleQueue()
    if args.stdin_events:
        threading.Thread(target=_read_events, args=(events,), name="sim-serve stdin", daemon=True).start()
    watchdog = sim.watch_wall_clock() if args.watchdog == "wall" else None
    told = hosts = plant_told = 0
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        sim.start()
        # What is loaded by now lives as long as the process: frozen out of the collector, a collection
        # walks only what came since, not the whole heap (a full one paused the nodes' answers by ms).
        gc.collect()
        gc.freeze()
        if realtime is not None:
            if realtime.asked_lock:
                from rig.realtime import lock_memory

                lock_memory(realtime)  # the nodes, the plant and the medium exist: all of it locked
            print(f"sim-serve: {realtime.line()}", flush=True)
        print(f"sim-serve: simulated {cfg.name} on {args.attach}, seed {seed}")
        print(f"connect: {_where(sim)}")
        overlay = host_config(Path(args.config) if args.config else DEFAULT_CONFIG, sim.connection())
        if args.write_config:
            from rig.yamlfile import write_atomically

            try:
                write_atomically(args.write_config, overlay)
            except OSError as exc:
                raise RigError(f"--write-config {args.write_config}: {exc.strerror or exc}") from None
            print(f"sim-serve: host config written to {args.write_config}")
        base_line, bus_keys = overlay.split("\n", 1)
        print("# the host's config (rig run --backend rig --config FILE) is these lines as a file:")
        print(base_line)
        print("# bus keys for a rig config:")
        print(bus_keys.rstrip())
        if args.attach == "virtual":
            print("# (virtual is in-process: only code inside this process can reach it)")
        print("# running; SIGINT or SIGTERM stops it", flush=True)
        while not stop.wait(0.05):
            sim.check()  # a failed node thread ends the command with its error, not a silent rig
            if sim.hosts > hosts:
                hosts = sim.hosts
                kept = ": plant and nodes made anew, at power-up" if sim.fresh_per_host else \
                    ": the arm where the last host left it"
                print(f"sim-serve: host {hosts} connected" + (kept if hosts > 1 else ""), flush=True)
            while not events.empty():
                print(_apply_event(sim, events.get()), flush=True)
            if sim.watchdog is not watchdog:  # made anew with the rig for a new host
                watchdog, told = sim.watchdog, 0
            if watchdog is not None and len(watchdog.trips) > told:
                with sim.lock:
                    new, told = watchdog.trips[told:], len(watchdog.trips)
                for trip in new:
                    print(f"sim-serve: {trip.name} (node {trip.node_id}) watchdog on the wall clock: no "
                          f"valid command for {trip.age_s:.4f} s; brake on, disabled", flush=True)
            plant_told = _tell_plant_stops(sim, plant_told)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        sim.stop()
    _tell_plant_stops(sim, plant_told)  # one in the last poll's interval is said too
    with sim.lock:
        counters = dict(sim.rig.counters)
        syncs = sim.rig.syncs
    print(f"sim-serve: stopped after {syncs} SYNCs; frames ignored: {counters or 'none'}")
    return 0

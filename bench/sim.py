"""The simulated rig's cost: CPU per SYNC cycle inside SimRig, and the round trip over each attachment.

    .venv/bin/python bench/sim.py [--cycles N] [--repeats R] [--no-attach] [--against REV] [--instructions]

1. SimRig alone: handle(SYNC) + handle(TORQUE_CMD), no I/O: median µs per cycle over R repeats, and
   what that is as CPU seconds per simulated second at the config's rate; the compiled core
   (sim_backend/csrc) and the Python reference side by side, interleaved repeat by repeat so both
   see the same machine load, with their ratio.
2. Round trip: a raw host (no HAL) sends SYNC and waits for every answer (ENC_STATE per joint, DAQ_A,
   DAQ_B), then sends TORQUE_CMD, over
   python-can virtual (the nodes answer inside the host's send, in this process), and from
   `rig sim-serve` processes over SLCAN on a pty (python-can's slcan), the serial framing on a pty
   (pyserial) and socketcand on 127.0.0.1
   (with and without python-can's tcp_tune, i.e. TCP_NODELAY on the host's socket).
   Median and 99th percentile per cycle, µs.
3. With `--against REV` (a git revision of this repository): the SimRig of this tree and of REV's
   (exported to a temporary folder, its C built there in place) side by side, compiled and Python
   (UARM_PURE_PYTHON=1), each repeat in a process of its own, interleaved repeat by repeat: median µs per
   cycle and their ratio, with the machine figure (bench/machine.py) before and after. With
   `--instructions` too, the instructions per cycle of each Python SimRig, counted by valgrind's callgrind
   (a run of `--cycles` + 200 cycles minus one of 200: start-up cancels), which the machine's load cannot
   move.
"""

from __future__ import annotations

import argparse
import os
import re
import select
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import can
import machine
import serial

from firmware_protocol import codec, cores
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.framing import FrameDecoder, encode_frame
from rig.loading import load_config
from sim_backend.attach.virtual import virtual_sim
from sim_backend.simrig import SimRig

M = codec.messages
COUNTER_MODULO = CATALOGUE.spec("SYNC").signal("counter").raw_max + 1  # 16: 4 bits
SERVE = (
    "import argparse, sys; from rig.cli import sim_serve; p = argparse.ArgumentParser();"
    " sim_serve.add_arguments(p); sys.exit(sim_serve.run(p.parse_args(sys.argv[1:])))"
)


def one_repeat(cfg, cycles: int, python: bool, chosen: bool = True) -> float:
    """Seconds per cycle of one SimRig over `cycles` SYNC + TORQUE_CMD pairs. `chosen`: this tree picks
    the implementation (cores.forcing); else the environment does (a worker of another tree)."""
    if chosen:
        with cores.forcing("python" if python else "compiled", "sim"):
            rig = SimRig(cfg, seed=0)
    else:
        rig = SimRig(cfg, seed=0)
    if (rig.core == "compiled") == python:
        raise SystemExit(f"wanted the {'python' if python else 'compiled'} simulator, got {rig.core}")
    rig.boot(0.0)
    for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
        rig.handle(*codec.encode(M.NMT(cmd, 0)))
    syncs = [codec.encode(M.SYNC(counter=k % COUNTER_MODULO)) for k in range(cycles)]
    torques = [codec.encode(M.TORQUE_CMD(0.05, 0.02, -0.01, k % COUNTER_MODULO)) for k in range(cycles)]
    handle = rig.handle
    start = time.perf_counter()
    for s, t in zip(syncs, torques, strict=True):
        handle(*s)
        handle(*t)
    return (time.perf_counter() - start) / cycles


def node_costs(cfg, cycles: int, repeats: int) -> dict[str, float]:
    """Median seconds per cycle of each core that can run here, the two interleaved repeat by repeat."""
    kinds = ["compiled", "python"] if cores.choose("sim") is not None else ["python"]
    per_cycle: dict[str, list[float]] = {k: [] for k in kinds}
    for _ in range(repeats):
        for kind in kinds:
            per_cycle[kind].append(one_repeat(cfg, cycles, kind == "python"))
    return {k: statistics.median(v) for k, v in per_cycle.items()}


ROOT = Path(__file__).resolve().parents[1]
BASE_CYCLES = 200  # the callgrind run whose count is subtracted (start-up, imports, boot)


def _tree_env(tree: Path, python: bool = True) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "UARM_PURE_PYTHON"}
    return {**env, "PYTHONPATH": str(tree), **({"UARM_PURE_PYTHON": "1"} if python else {})}


def tree_repeat(tree: Path, cycles: int, python: bool = True) -> float:
    """Seconds per cycle of the SimRig of the source tree `tree` (its Python or its compiled hardware),
    in a process of its own."""
    worker = [sys.executable, str(Path(__file__).resolve()), "--cycles", str(cycles),
              "--worker" if python else "--compiled-worker"]
    proc = subprocess.run(worker, capture_output=True, text=True, env=_tree_env(tree, python), cwd=tree,
                          timeout=600)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: the worker failed: {proc.stderr.strip()[-400:]}")
    return float(proc.stdout.split()[-1])


def tree_instructions(tree: Path, cycles: int) -> float:
    """Instructions per cycle of the Python SimRig of `tree`: callgrind, (BASE + cycles) - (BASE) runs."""
    counts = []
    for n in (BASE_CYCLES, BASE_CYCLES + cycles):
        proc = subprocess.run(
            ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
             str(Path(__file__).resolve()), "--worker", "--cycles", str(n)],
            capture_output=True, text=True, env=_tree_env(tree), cwd=tree, timeout=1800)
        found = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
        if proc.returncode != 0 or found is None:
            raise SystemExit(f"{tree}: callgrind run failed: {proc.stderr.strip()[-400:]}")
        counts.append(int(found.group(1)))
    return (counts[1] - counts[0]) / cycles


def against(rev: str, cycles: int, repeats: int, instructions: bool) -> None:
    """This tree's SimRig beside REV's, compiled and Python, same cycles, interleaved repeat by repeat."""
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp)
        archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, timeout=120)
        if archive.returncode != 0:
            raise SystemExit(f"git archive {rev}: {archive.stderr.decode().strip()}")
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive.stdout, check=True, timeout=120)
        build = subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=old,
                               capture_output=True, text=True, timeout=900)
        kinds = ["compiled", "python"] if build.returncode == 0 and cores.built("sim") else ["python"]
        trees = {rev: old, "this tree": ROOT}
        times: dict[tuple[str, str], list[float]] = {(k, n): [] for k in kinds for n in trees}
        with machine.around():
            for _ in range(repeats):
                for kind in kinds:
                    for name, tree in trees.items():
                        times[kind, name].append(tree_repeat(tree, cycles, kind == "python"))
        print(f"SimRig, one SYNC + TORQUE_CMD, median over {repeats} x {cycles} cycles, "
              "each in its own process, interleaved:")
        med = {k: statistics.median(v) * 1e6 for k, v in times.items()}
        print(f"  {'':<10}{rev:>12}{'this tree':>12}{'ratio':>8}")
        for kind in kinds:
            a, b = med[kind, rev], med[kind, "this tree"]
            print(f"  {kind:<10}{a:>9.1f} µs{b:>9.1f} µs{a / b:>7.2f}x")
        if not instructions:
            return
        if shutil.which("valgrind") is None:
            print("valgrind is not installed: no instruction counts")
            return
        count = {name: tree_instructions(tree, cycles) for name, tree in trees.items()}
        print(f"instructions per cycle (callgrind, {BASE_CYCLES} + {cycles} cycles - {BASE_CYCLES}):")
        for name in trees:
            print(f"  {name:<12}{count[name]:>10,.0f}")
        print(f"  {rev} / this tree: {count[rev] / count['this tree']:.2f}x")


def answer_ids(cfg) -> frozenset[int]:
    """The frames that answer a SYNC on this rig: each joint's ENC_STATE and the DAQ's two frames."""
    ids = {CATALOGUE.frame_id("ENC_STATE", j.node_id) for j in cfg.joints}
    return frozenset(ids | {CATALOGUE.frame_id(n, cfg.sensor.node_id) for n in ("DAQ_A", "DAQ_B")})


def round_trips(send, recv, cycles: int, answers: frozenset[int]) -> list[float]:
    """SYNC -> every answer -> TORQUE_CMD, `cycles` times after activation; seconds per cycle."""
    for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
        send(*codec.encode(M.NMT(cmd, 0)))
    out = []
    for k in range(cycles):
        start = time.perf_counter()
        send(*codec.encode(M.SYNC(counter=k % COUNTER_MODULO)))
        got = 0
        while got < len(answers):
            frame = recv(1.0)
            if frame is None:
                raise SystemExit(f"cycle {k}: no answer within 1 s")
            got += frame[0] in answers
        send(*codec.encode(M.TORQUE_CMD(0.05, 0.02, -0.01, k % COUNTER_MODULO)))
        out.append(time.perf_counter() - start)
    return out


def can_io(bus):
    def send(fid, data):
        bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    def recv(timeout):
        m = bus.recv(timeout)
        return None if m is None else (m.arbitration_id, bytes(m.data))

    return send, recv


def serial_io(port):
    decoder, pending = FrameDecoder(), []

    def send(fid, data):
        port.write(encode_frame(fid, data))

    def recv(timeout):
        deadline = time.perf_counter() + timeout
        while not pending:  # a read may end inside a frame: keep reading until one is whole
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            port.timeout = left
            pending.extend(decoder.feed(port.read(max(1, port.in_waiting))))
        return pending.pop(0)

    return send, recv


def serve(attach: str):
    proc = subprocess.Popen([sys.executable, "-c", SERVE, "--attach", attach], stdout=subprocess.PIPE)
    buf, deadline = b"", time.monotonic() + 30.0
    while b"# running" not in buf:
        if time.monotonic() > deadline or proc.poll() is not None:
            proc.kill()
            raise SystemExit(f"sim-serve --attach {attach} did not start")
        if select.select([proc.stdout], [], [], 0.5)[0]:
            buf += os.read(proc.stdout.fileno(), 4096)
    where = next(line for line in buf.decode().splitlines() if line.startswith("connect: "))
    return proc, where.removeprefix("connect: ")


def over(attach: str, cfg, cycles: int, tune: bool = False) -> list[float]:
    if attach == "virtual":
        channel = f"bench-{uuid.uuid4().hex}"
        with virtual_sim(cfg, seed=0, channel=channel):
            bus = can.Bus(interface="virtual", channel=channel)
            try:
                return round_trips(*can_io(bus), cycles, answer_ids(cfg))
            finally:
                bus.shutdown()
    proc, where = serve(attach)
    try:
        if attach == "serial":
            port = serial.serial_for_url(where, timeout=0)
            try:
                return round_trips(*serial_io(port), cycles, answer_ids(cfg))
            finally:
                port.close()
        if attach == "slcan":
            bus = can.Bus(interface="slcan", channel=where, bitrate=cfg.bus.can.bitrate, sleep_after_open=0)
        else:
            host, port = where.split(":")
            bus = can.Bus(interface="socketcand", channel=cfg.bus.can.channel, host=host, port=int(port),
                          tcp_tune=tune)
        try:
            return round_trips(*can_io(bus), cycles, answer_ids(cfg))
        finally:
            bus.shutdown()
    finally:
        proc.terminate()
        proc.wait(10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-attach", action="store_true", help="only SimRig itself, no round trips")
    ap.add_argument("--against", metavar="REV", help="the Python core of this tree beside REV's")
    ap.add_argument("--instructions", action="store_true", help="with --against: callgrind counts too")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # one repeat, Python
    ap.add_argument("--compiled-worker", action="store_true", help=argparse.SUPPRESS)  # ... compiled
    args = ap.parse_args()
    cfg = load_config()
    if args.worker or args.compiled_worker:  # the tree on PYTHONPATH, its choice by the environment
        print(one_repeat(cfg, args.cycles, python=args.worker, chosen=False))
        return
    if args.against:
        against(args.against, args.cycles, args.repeats, args.instructions)
        return
    print(f"simulator: {cores.automatic('sim')}")
    print(f"machine: {machine.line()}")
    costs = node_costs(cfg, args.cycles, args.repeats)
    print(f"SimRig, one SYNC + TORQUE_CMD, no I/O, median over {args.repeats} x {args.cycles} cycles:")
    print(f"{'core':<12}{'µs/cycle':>10}{'CPU s per simulated s':>24}")
    for kind, sec in costs.items():
        print(f"{kind:<12}{sec * 1e6:>10.1f}{sec * cfg.timing.rate_hz:>24.3f}")
    if len(costs) == 2:
        print(f"python / compiled: {costs['python'] / costs['compiled']:.1f}x")
    if args.no_attach:
        return
    print(f"{'round trip per cycle':<24}{'median µs':>12}{'p99 µs':>10}")
    runs = [(a, False) for a in ("virtual", "slcan", "serial", "socketcand")] + [("socketcand", True)]
    for attach, tune in runs:
        rt = sorted(over(attach, cfg, args.cycles, tune))
        p99 = rt[min(len(rt) - 1, int(0.99 * len(rt)))]
        label = attach + (" tcp_tune" if tune else "")
        print(f"{label:<24}{statistics.median(rt) * 1e6:>12.0f}{p99 * 1e6:>10.0f}")


if __name__ == "__main__":
    main()

"""Hardware-in-the-loop across processes: `rig run --backend rig` against `rig sim-serve`, wall-clock paced.

    .venv/bin/python bench/hil.py [--attach serial serial-tcp socketcand slcan] [--rate 1000 500] [--runs 2]
                                  [--duration 4] [--nice N | --fifo P | --realtime P] [--load N]

For each attachment and rate: one `rig sim-serve` process, then `--runs` host runs in a row against it (the
server makes its plant and nodes anew for each new host), each the whole experiment. Per run it prints
whether it completed, or at which cycle which check tripped; the overruns (count and share of cycles); the
cycle-start lateness p50/p99 (metrics.json's late_us); the missing and stale frames; and the load it ran
under: the share of both cores busy during the run, and how much of that was other processes (not the
host or sim-serve). A summary per attachment and rate follows. `--nice N` starts both processes at
niceness N (negative: ahead of other work; needs the privilege), as `nice -n N rig ...` would;
`--fifo P` starts them SCHED_FIFO at priority P, as `chrt -f P rig ...` would; `--realtime P` passes
the rig's own `--realtime P` to both (SCHED_FIFO with locked memory, rights checked first).
`--load N` runs N CPU hogs of the bench's own beside each run (each bounded to the run's time bound on
its own, and ended by the bench when the run ends): a lab PC with a browser, Foxglove and a monitor.
The summary table at the end is what the README prints.

First it prints the machine figure (`python -m timeit "sum(range(1000))"`) and the serial line's byte
budget of one cycle at the configured baud rate: on a pty the bytes take no wire time, on a real line
they do. These numbers move with the load of the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import machine
import yaml

NAN = float("nan")
RIG = str(Path(sys.executable).parent / "rig")  # the venv's console script
START_TIMEOUT_S = 30.0
RUN_TIMEOUT_S = 120.0  # beyond the run's own duration
HOG = "import time\nend = time.monotonic() + {bound}\nwhile time.monotonic() < end:\n    pass\n"
TICK = os.sysconf("SC_CLK_TCK")
FIFO_BASE = 1000  # a --fifo priority is passed around as FIFO_BASE + priority


def line_budget(rate_hz: float) -> str:
    """Bytes of one cycle on the serial line each way, and their wire time at the config's baud rate."""
    from firmware_protocol.catalogue import CATALOGUE
    from firmware_protocol.framing import encode_frame, encode_frames
    from rig.loading import load_config

    cfg = load_config()

    def frame(name: str) -> tuple[int, bytes]:  # COBS adds one byte to any short packet: content is moot
        spec = CATALOGUE.spec(name)
        return spec.base_id, bytes(spec.length)

    sync = len(encode_frame(*frame("SYNC")))
    down = sync + len(encode_frame(*frame("TORQUE_CMD")))
    up = len(encode_frames([frame("ENC_STATE")] * cfg.n_joints + [frame("DAQ_A"), frame("DAQ_B")]))
    baud = cfg.bus.serial.baudrate
    bit_s = 10 / baud  # 8N1: a start and a stop bit around each byte
    sync_s = sync * bit_s
    return (f"serial line at {baud:,} baud (8N1): host -> rig {down} B a cycle "
            f"({down * bit_s * 1e6:.0f} µs), "
            f"rig -> host {up} B ({up * bit_s * 1e6:.0f} µs); SYNC out + answers back "
            f"{sync_s * 1e6 + up * bit_s * 1e6:.0f} µs of the {1e6 / rate_hz:.0f} µs period (deadline "
            f"{cfg.timing.deadline_fraction:g} of it); a pty moves the bytes with no wire time")


def transport_cost(cycles: int = 2000) -> str:
    """The host transport's own share of a cycle on a pty, no simulator: SYNC out, a burst of the five
    answers in (written by this process on the master side), TORQUE_CMD out; through pyserial's calls
    (what URL handlers still use) and on the descriptor (device nodes, socket://), interleaved."""
    import statistics

    from firmware_protocol.framing import encode_frames
    from rig.config.bus import SerialBusConfig
    from rig.transport.serial_port import SerialTransport

    burst = encode_frames([(0x181 + i, bytes(4)) for i in range(3)] + [(0x284, bytes(7)), (0x384, bytes(7))])
    from firmware_protocol.framing import encode_frame

    sent = len(encode_frame(0x080, b"\x00")) + len(encode_frame(0x100, bytes(7)))
    master, slave = os.openpty()
    t = SerialTransport.open(SerialBusConfig(url=os.ttyname(slave)))
    os.close(slave)
    fd = t._fd
    times: dict[str, list[float]] = {"pyserial": [], "descriptor": []}
    try:
        for k in range(cycles):
            way = "descriptor" if k % 2 else "pyserial"
            t._fd = fd if way == "descriptor" else None
            start = time.perf_counter()
            t.send(0x080, b"\x00")
            os.write(master, burst)  # the rig's answers, all there by the first read
            for _ in range(5):
                t.recv(0.1)
            t.send(0x100, bytes(7))
            times[way].append(time.perf_counter() - start)
            got = 0
            while got < sent:  # all of it: under load the pty hands bytes over late, in parts
                got += len(os.read(master, 4096))
    finally:
        t._fd = fd
        t.close()
        os.close(master)
    a, b = (statistics.median(times[w]) * 1e6 for w in ("pyserial", "descriptor"))
    return (f"host serial transport, one cycle's I/O on a pty (no simulator), median of {cycles // 2}: "
            f"through pyserial's calls {a:.0f} µs, on the descriptor {b:.0f} µs ({a / b:.1f}x)")


def cpu_ticks() -> tuple[int, int]:
    """(busy, total) jiffies of the whole machine so far."""
    with open("/proc/stat") as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    idle = fields[3] + fields[4]  # idle + iowait
    total = sum(fields[:8])  # user nice system idle iowait irq softirq steal
    return total - idle, total


def process_ticks(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def hogs(n: int, bound_s: float) -> list[subprocess.Popen]:
    """N busy processes, each ending on its own after bound_s (if the bench dies first)."""
    return [subprocess.Popen([sys.executable, "-c", HOG.format(bound=bound_s)]) for _ in range(n)]


def end(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def serve(kind: str, nice: int, rt: list[str]) -> tuple[subprocess.Popen, dict]:
    """Start `rig sim-serve --attach kind`; return it and the bus keys it printed."""
    attach = ["--attach", "serial", "--line", "tcp"] if kind == "serial-tcp" else ["--attach", kind]
    proc = subprocess.Popen([RIG, "sim-serve", *attach, *rt], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, preexec_fn=_niceness(nice))
    fd, buf, deadline = proc.stdout.fileno(), b"", time.monotonic() + START_TIMEOUT_S
    while b"# running" not in buf and time.monotonic() < deadline:  # unbuffered: select sees it all
        if select.select([fd], [], [], max(deadline - time.monotonic(), 0.0))[0]:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            buf += chunk
    text = buf.decode()
    if "# running" not in text:
        proc.kill()
        raise SystemExit(f"sim-serve --attach {kind} did not start: {text}{proc.stderr.read().decode()}")
    body = [ln for ln in text.splitlines(keepends=True) if not ln.startswith(("#", "sim-serve", "connect"))]
    return proc, yaml.safe_load("".join(body))


def _niceness(nice: int):  # noqa: ANN202 - a preexec_fn
    """nice > 0 or < 0: that niceness; FIFO_BASE + p: SCHED_FIFO priority p (--fifo)."""
    if not nice:
        return None
    if nice > FIFO_BASE:
        return lambda: os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(nice - FIFO_BASE))
    return lambda: os.nice(nice)


def host_config(keys: dict, folder: Path, rate_hz: float) -> Path:
    data = yaml.safe_load(Path("configs/uarm.yaml").read_text(encoding="utf-8"))
    data["bus"].update(keys["bus"])
    data["timing"]["rate_hz"] = rate_hz
    path = folder / f"hil-{rate_hz:g}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def config_refused(path: Path) -> str | None:
    """Why `rig run` would refuse this host config (its one-line error), or None."""
    from rig.config import ConfigError
    from rig.loading import load_config

    try:
        load_config(path)
    except ConfigError as exc:
        return " ".join(str(exc).split())
    return None


def one_run(cfg: Path, out: Path, duration: float, nice: int, server_pid: int, rt: list[str],
            load: int) -> dict:
    before = set(out.glob("*")) if out.exists() else set()
    bound = duration + RUN_TIMEOUT_S
    hogging = hogs(load, bound)
    try:
        busy0, total0 = cpu_ticks()
        server0 = process_ticks(server_pid)
        children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run([RIG, "run", "--backend", "rig", "--config", str(cfg), "--out", str(out),
                               "--duration", str(duration), *rt], capture_output=True, text=True,
                              timeout=bound, preexec_fn=_niceness(nice))
        children1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        busy1, total1 = cpu_ticks()
        server1 = process_ticks(server_pid)
    finally:
        end(hogging)
    ours = (server1 - server0) / TICK + (
        children1.ru_utime + children1.ru_stime - children0.ru_utime - children0.ru_stime)
    span = (total1 - total0) / TICK  # CPU-seconds the machine had (both cores)
    new = set(out.glob("*")) - before
    if len(new) != 1:
        raise SystemExit(f"rig run made no run folder (exit {proc.returncode}): {proc.stderr[-2000:]}")
    (folder,) = new
    metrics = json.loads((folder / "metrics.json").read_text())
    stop = json.loads((folder / "stop.json").read_text())
    metrics["late_us_max"] = late_max_us(folder)
    return {"code": proc.returncode, "stop": stop, "busy": (busy1 - busy0) / max(total1 - total0, 1),
            "others": max((busy1 - busy0) / TICK - ours, 0.0) / span if span else NAN, **metrics}


def late_max_us(folder: Path) -> float:
    """The largest cycle-start lateness of the run, µs, from its record."""
    from rig.runlog.record import read_record

    try:
        late = read_record(folder / "samples.bin").column("late_us")
    except (OSError, ValueError, KeyError):
        return NAN
    return float(late.max()) if late.size else NAN


def _trip(stop: dict) -> str:
    """The check that tripped and its cycle; for a stop that was no check (an error), its reason."""
    if stop.get("check"):
        return f"{stop['check']} @ {stop.get('cycle', '?')}"
    return f"{stop.get('reason', '?')[:20]} @ {stop.get('cycle', '?')}"


def fmt_row(kind: str, rate: float, i: int, m: dict) -> str:
    stop = m["stop"]
    what = "completed" if stop.get("ok") else _trip(stop)
    return (f"{kind:<11}{rate:>6g} {i:>3} {what:<26}{m['cycles']:>6} {m.get('overruns', 0):>5} "
            f"{m.get('overrun_fraction', 0):>6.1%} {m.get('late_us_p50', NAN):>8.0f} "
            f"{m.get('late_us_p99', NAN):>8.0f} {m.get('missing_frames', 0):>7} "
            f"{m.get('stale_frames', 0):>6} {m['busy']:>5.0%} {m['others']:>6.0%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--attach", nargs="+", default=["serial", "serial-tcp", "socketcand", "slcan"],
                        help="serial: the framing on a pty; serial-tcp: the same over 127.0.0.1 (socket://)")
    parser.add_argument("--rate", nargs="+", type=float, default=[1000.0],
                        help="control rates, Hz (the rig's is 1000)")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--nice", type=int, default=0, help="niceness of sim-serve and the host (default 0)")
    parser.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                        help="sim-serve and the host SCHED_FIFO at this priority (1-99; needs the privilege)")
    parser.add_argument("--realtime", type=int, default=0, metavar="PRIO",
                        help="pass the rig's own --realtime PRIO to both (SCHED_FIFO, memory locked)")
    parser.add_argument("--load", type=int, default=0, metavar="N",
                        help="N CPU hogs of the bench's own beside each run (default 0)")
    args = parser.parse_args()
    rt = ["--realtime", str(args.realtime)] if args.realtime else []
    if args.fifo:
        args.nice = FIFO_BASE + args.fifo
    os.chdir(Path(__file__).resolve().parent.parent)
    sys.path.insert(0, os.getcwd())
    sched = (f"rig --realtime {args.realtime}" if args.realtime else f"SCHED_FIFO {args.fifo}" if args.fifo
             else f"niceness {args.nice}")
    before = machine.line()
    print(f"machine: {before}; both processes at {sched}; {args.load} CPU hogs beside each run")
    for rate in args.rate:
        print(line_budget(rate))
    print(transport_cost())
    print("busy: both cores' busy share during the run; others: the part of it not taken by the host or "
          "sim-serve; late: cycle-start lateness, µs")
    header = (f"{'attach':<11}{'rate':>6} {'run':>3} {'result':<26}{'cycles':>6} {'overr':>5} {'share':>6} "
              f"{'late p50':>8} {'late p99':>8} {'missing':>7} {'stale':>6} {'busy':>5} {'others':>6}")
    print(header, flush=True)
    results: dict[tuple[str, float], list[dict]] = {}
    for kind in args.attach:
        for rate in args.rate:
            proc, keys = serve(kind, args.nice, rt)
            try:
                with tempfile.TemporaryDirectory() as tmp:
                    cfg = host_config(keys, Path(tmp), rate)
                    refused = config_refused(cfg)
                    if refused is not None:  # e.g. a rate whose missing-frame window outlasts a watchdog
                        print(f"{kind:<11}{rate:>6g}     refused by the config: {refused}", flush=True)
                        continue
                    for i in range(args.runs):
                        m = one_run(cfg, Path(tmp) / "runs", args.duration, args.nice, proc.pid, rt,
                                    args.load)
                        results.setdefault((kind, rate), []).append(m)
                        print(fmt_row(kind, rate, i + 1, m), flush=True)
                        if not m["stop"].get("ok") and not m["stop"].get("check"):
                            print(f"    stop: {m['stop'].get('message', m['stop'])}", flush=True)
            finally:
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
    after = machine.line()
    print(f"\nsummary: {args.duration:g} s runs, {sched}, {args.load} CPU hogs (goal at 1 kHz: every run "
          "completed, missing frames and overruns <= 0.1 % of cycles, late p99 <= 100 µs)")
    print(f"machine before: {before}\nmachine after:  {after}")
    print(f"{'attach':<11}{'rate':>6} {'completed':>9} {'first trip':<26} {'overruns max':>12} "
          f"{'missing max':>11} {'late p50':>9} {'late p99':>9} {'late max':>11} {'others':>7}")
    for (kind, rate), ms in results.items():
        done = sum(1 for m in ms if m["stop"].get("ok"))
        trips = [m["stop"] for m in ms if not m["stop"].get("ok")]
        first = _trip(trips[0]) if trips else "-"
        p50 = "/".join(f"{m.get('late_us_p50', NAN):.0f}" for m in ms)
        p99 = "/".join(f"{m.get('late_us_p99', NAN):.0f}" for m in ms)
        worst = max(m.get("overrun_fraction", 0.0) for m in ms)
        missing = max(m.get("missing_frames", 0) / max(m["cycles"], 1) for m in ms)
        top = "/".join(f"{m.get('late_us_max', NAN):.0f}" for m in ms)
        others = "/".join(f"{m['others']:.0%}" for m in ms)
        print(f"{kind:<11}{rate:>6g} {done:>4}/{len(ms):<4} {first:<26} {worst:>12.2%} {missing:>11.2%} "
              f"{p50:>9} {p99:>9} {top:>11} {others:>7}")


if __name__ == "__main__":
    main()

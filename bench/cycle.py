"""What one control cycle costs the host, and what a whole cycle takes over each bus.

    .venv/bin/python bench/cycle.py [--cycles N]

1. host cost: Rig.cycle() + Rig.write() over an in-memory transport that answers every SYNC at once with
   the 5 frames of its counter: SYNC encode, 5 decodes, encoder/DAQ conversions, the RigState, the
   TORQUE_CMD encode. No controller, no bus.
2. host compute of FS1: the same plus Cycle.values (estimator, supervisor, controller, the record's row),
   i.e. decode -> estimate -> supervise -> control -> encode, once with the compiled cores, once with them
   but the supervisor's Python checks alone (no screen: what the screen saves), and once with the Python
   fallback (UARM_PURE_PYTHON=1), each in a process of its own, side by side.
3. the in-process bus per frame, python-can's stock `virtual` beside our `uarm-sim`, measured the same
   way in this run (bench/bus.py): python-can's API alone (one bus sends, another receives), and the
   lockstep cycle through CanTransport (7 frames a cycle, the rig's answers replayed).
4. round trip per cycle (SYNC out .. all 5 answers in, plus the TORQUE_CMD out) over python-can virtual
   (the simulated rig in this process, on another thread: its plant step is included) and over SLCAN on
   a pty (the simulated rig in another process, python-can's own slcan driver on this side), and over
   the serial framing on a pty (the same, with rig's serial transport).
Prints medians and p99 in µs. Numbers depend on the machine; the README quotes this 2-core one.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import select
import subprocess
import sys
import time
from collections import deque

import machine
import numpy as np

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import NodeState, decode, encode, messages
from rig.clock import LockstepClock
from rig.config import RigConfig
from rig.config.bus import SerialBusConfig
from rig.hal import Rig
from rig.loading import load_config
from rig.transport import CanTransport, Frame, Transport, open_transport


class InstantRig(Transport):
    """In memory: heartbeats on NMT, and the 5 state frames of counter k the moment SYNC(k) is sent."""

    name = "memory"

    def __init__(self, cfg: RigConfig) -> None:
        super().__init__()
        self._queue: deque[Frame] = deque()
        ids = [j.node_id for j in cfg.joints]
        daq = cfg.sensor.node_id
        self._answers = []
        for k in range(16):
            frames = [
                encode(
                    messages.ENC_STATE(
                        node=n,
                        count=1000 * n + k,
                        enabled=True,
                        brake_engaged=False,
                        fault=False,
                        watchdog_tripped=False,
                        counter=k,
                    )
                )
                for n in ids
            ]
            frames.append(
                encode(
                    messages.DAQ_A(
                        node=daq,
                        ch_1=100,
                        ch_2=-200,
                        ch_3=300,
                        sat_1=False,
                        sat_2=False,
                        sat_3=False,
                        counter=k,
                    )
                )
            )
            frames.append(
                encode(
                    messages.DAQ_B(
                        node=daq, ch_4=-50, ch_5=60, ch_6=70, sat_4=False, sat_5=False, sat_6=False, counter=k
                    )
                )
            )
            self._answers.append([Frame(fid, data, 0.0) for fid, data in frames])
        self._by_sync = {encode(messages.SYNC(counter=k))[1]: self._answers[k] for k in range(16)}
        self._heartbeats = [
            Frame(*encode(messages.HEARTBEAT(node=n, state=NodeState.OPERATIONAL, counter=0)), 0.0)
            for n in [*ids, daq]
        ]

        self._queue.extend(self._heartbeats)
        self._sync, self._nmt = CATALOGUE.frame_id("SYNC"), CATALOGUE.frame_id("NMT")

    def send(self, frame_id: int, data: bytes) -> None:
        if frame_id == self._sync:
            self._queue.extend(self._by_sync[data])
        elif frame_id == self._nmt:
            self._queue.extend(self._heartbeats)

    def recv(self, timeout: float) -> Frame | None:
        return self._queue.popleft() if self._queue else None

    def _close(self) -> None:
        pass


def run_cycles(rig: Rig, n: int) -> np.ndarray:
    """Per-cycle time of cycle() + write() in µs, GC paused so a collection does not land in a sample."""
    tau = np.zeros(rig.cfg.n_joints)
    out = np.empty(n)
    gc.collect()
    gc.disable()
    try:
        for i in range(n):
            t0 = time.perf_counter_ns()
            s = rig.cycle()
            rig.write(tau)
            out[i] = (time.perf_counter_ns() - t0) / 1e3
            if s.missing:
                raise SystemExit(f"cycle {i}: missing {s.missing}: the bus did not keep up")
    finally:
        gc.enable()
    return out


def report(label: str, us: np.ndarray) -> None:
    print(f"{label:<48} median {np.median(us):8.1f} µs   p99 {np.percentile(us, 99):8.1f} µs   (n={us.size})")


def host_cost(cfg: RigConfig, n: int) -> None:
    with Rig(cfg, InstantRig(cfg), clock=LockstepClock(cfg.timing)) as rig:
        rig.configure()
        rig.activate()
        run_cycles(rig, 500)  # warm-up
        report("host cost: cycle()+write(), no bus", run_cycles(rig, n))
    frames = InstantRig(cfg)._answers[3]
    torque = messages.TORQUE_CMD(torque_1=0.1, torque_2=-0.2, torque_3=0.3, counter=3)
    reps = 20000
    t0 = time.perf_counter_ns()
    for _ in range(reps):
        for f in frames:
            decode(f.id, f.data)
        encode(torque)
    print(
        f"{'  of which codec: 5 decodes + 1 encode':<48} {(time.perf_counter_ns() - t0) / 1e3 / reps:8.1f} µs"
    )


def host_compute(cfg: RigConfig, n: int, controller: str, supervisor: str = "auto") -> np.ndarray:
    """Per-cycle µs of cycle() + Cycle.values + write() for one controller over the in-memory transport."""
    from rig import kernel
    from rig.control import make_controller
    from rig.estimation import make_estimator
    from rig.experiment.cycle import Cycle
    from rig.model.reference import JointReference
    from rig.safety import Supervisor

    cfg = cfg.model_copy(update={"control": cfg.control.model_copy(update={"controller": controller})})
    ref = JointReference.from_config(cfg)
    period = cfg.timing.period

    class OnTrajectory(InstantRig):
        """The 5 frames of cycle k carry the reference's encoder counts, so the controller runs on a
        realistic state (no joint-limit trip) without a plant. They are made before the timing starts:
        what is timed is the host's work, not this stand-in's."""

        def __init__(self, cfg: RigConfig, cycles: int) -> None:
            super().__init__(cfg)
            from rig.devices.encoder import EncoderScale

            self.k = 0
            scales = [EncoderScale.from_config(j.encoder) for j in cfg.joints]
            ids = [j.node_id for j in cfg.joints]
            daq = cfg.sensor.node_id
            mod = 1 << CATALOGUE.spec("ENC_STATE").signal("count").length
            self._cycles = []
            for k in range(cycles + 1):
                frames = []
                q = ref(k * period)[0]
                counter = k % 16
                for node, qi, scale in zip(ids, q.tolist(), scales, strict=True):
                    count = scale.to_counts(qi) % mod
                    count = count - mod if count >= mod >> 1 else count
                    frames.append(Frame(*encode(messages.ENC_STATE(
                        node=node, count=count, enabled=True, brake_engaged=False, fault=False,
                        watchdog_tripped=False, counter=counter)), 0.0))
                if (k + 1) % 100 == 0:  # the nodes' heartbeats, at their 0.1 s period
                    frames.extend(self._heartbeats)
                j = (k + 1) % 7  # a live ADC's noise moves its codes (a frozen one trips sensor_frozen)
                frames.append(Frame(*encode(messages.DAQ_A(
                    node=daq, ch_1=100 + j, ch_2=-200 - j, ch_3=300 + j, sat_1=False, sat_2=False,
                    sat_3=False, counter=counter)), 0.0))
                frames.append(Frame(*encode(messages.DAQ_B(
                    node=daq, ch_4=-50 - j, ch_5=60 + j, ch_6=70 - j, sat_4=False, sat_5=False,
                    sat_6=False, counter=counter)), 0.0))
                self._cycles.append(frames)

        def send(self, frame_id: int, data: bytes) -> None:
            if frame_id == self._sync:
                self._queue.extend(self._cycles[self.k])
                self.k += 1
            else:
                super().send(frame_id, data)

    out = np.empty(n)
    with Rig(cfg, OnTrajectory(cfg, n), clock=LockstepClock(cfg.timing)) as rig:
        rig.configure()
        rig.activate()
        cycle = Cycle(cfg, make_estimator(cfg), make_controller(cfg), Supervisor(cfg, core=supervisor))
        gc.collect()
        gc.disable()
        try:
            for i in range(n):
                t0 = time.perf_counter_ns()
                rig.write(cycle.values(rig.cycle())[1])  # what the runner calls: row and command
                out[i] = (time.perf_counter_ns() - t0) / 1e3
        finally:
            gc.enable()
    host = kernel.ran(cycle.estimator, cycle.controller)
    print(f"HOSTCOMPUTE {np.median(out[200:]):.2f} {np.percentile(out[200:], 99):.2f} {host}, "
          f"supervisor's screen {cycle.supervisor.core}")
    return out


def host_compute_side_by_side(n: int, controller: str = "fs1") -> None:
    """The compiled kernel and the Python fallback, each in its own process, printed side by side."""
    results = {}
    for label, env, supervisor in (("compiled", {}, "auto"), ("no screen", {}, "python"),
                                   ("fallback", {"UARM_PURE_PYTHON": "1"}, "auto")):
        proc = subprocess.run([sys.executable, __file__, "--section", "host-compute", "--cycles", str(n),
                               "--controller", controller, "--supervisor", supervisor], capture_output=True,
                              text=True, timeout=600, env={**os.environ, **env})
        line = next((x for x in proc.stdout.splitlines() if x.startswith("HOSTCOMPUTE")), None)
        if line is None:
            print(f"host compute ({label}): failed: {proc.stderr.strip()[-300:]}")
            continue
        _, med, p99, core = line.split(maxsplit=3)
        results[label] = float(med)
        print(f"{'host compute ' + controller.upper() + ' (' + label + ')':<48} "
              f"median {float(med):8.1f} µs   p99 {float(p99):8.1f} µs   (n={n}; kernel {core})")
    if len(results) == 3:
        print(f"{'  no screen / compiled':<48} {results['no screen'] / results['compiled']:8.2f}x")
        print(f"{'  fallback / compiled':<48} {results['fallback'] / results['compiled']:8.2f}x")


def bus_per_frame(cycles: int) -> None:
    """µs a frame on the in-process bus, stock `virtual` beside `uarm-sim`: bench/bus.py's measurements
    (thread CPU time, cases interleaved, median of batches); bench/bus.py alone also gives the split."""
    import bus as bus_bench  # bench/bus.py, beside this script

    n, count = max(cycles // 20, 200), 15
    stock, ours = bus_bench.api_per_frame(n * bus_bench.FRAMES_PER_CYCLE, count)
    got = bus_bench.lockstep(bus_bench.recorded_answers(), n, count)
    replay, virtual = got["replay bare"], got["virtual bare"]
    print(f"{'bus per frame, python-can API: stock virtual':<48} median {stock:8.2f} µs")
    print(f"{'bus per frame, python-can API: uarm-sim':<48} median {ours:8.2f} µs   "
          f"({stock / ours:.1f}x less)")
    print(f"{'bus per frame, lockstep via CanTransport: virtual':<48} median {virtual:8.2f} µs")
    print(f"{'bus per frame, lockstep via CanTransport: uarm-sim':<48} median {replay:8.2f} µs   "
          f"({virtual / replay:.1f}x less; goal <= 2)")


def with_channel(cfg: RigConfig, channel: str) -> RigConfig:
    can_cfg = cfg.bus.can.model_copy(update={"channel": channel})
    return cfg.model_copy(update={"bus": cfg.bus.model_copy(update={"can": can_cfg})})


def over_virtual(cfg: RigConfig, n: int) -> None:
    try:
        from sim_backend.attach.virtual import virtual_sim
    except ImportError:
        print("virtual + simulated rig: sim_backend.attach.virtual not available, skipped")
        return
    cfg = with_channel(cfg, f"bench-{time.monotonic_ns()}")
    with (
        virtual_sim(cfg, seed=0),
        Rig(cfg, CanTransport.open(cfg.bus.can), clock=LockstepClock(cfg.timing)) as rig,
    ):
        rig.configure()
        rig.activate()
        run_cycles(rig, 200)
        report("round trip, virtual, simulated rig (its thread)", run_cycles(rig, n))


def over_inproc(cfg: RigConfig, n: int) -> None:
    from sim_backend.attach.inproc import inproc_sim

    with inproc_sim(cfg, seed=0) as sim:
        host_cfg = sim.host_config(cfg)
        with Rig(host_cfg, CanTransport.open(host_cfg.bus.can), clock=LockstepClock(cfg.timing)) as rig:
            rig.configure()
            rig.activate()
            run_cycles(rig, 200)
            report("round trip, uarm-sim, simulated rig (inline)", run_cycles(rig, n))


SERVER = """
import sys
from rig.loading import load_config
from sim_backend.attach.{module} import {cls}
with {cls}(load_config(), seed=0) as sim:
    print(sim.path, flush=True)
    sys.stdin.read()  # until the bench closes our stdin
"""


START_TIMEOUT_S = 30.0  # for the simulator process to import and print its pty path (a loaded machine)


def first_line(proc: subprocess.Popen, what: str, timeout: float = START_TIMEOUT_S) -> str:
    """The child's first line on stdout, waited for with a deadline; exits naming why if there is none."""
    fd, buf = proc.stdout.fileno(), b""
    deadline = time.monotonic() + timeout
    while b"\n" not in buf:
        left = deadline - time.monotonic()
        if left <= 0:
            proc.kill()
            raise SystemExit(f"{what} printed nothing within {timeout} s")
        if select.select([fd], [], [], left)[0]:
            chunk = os.read(fd, 4096)
            if not chunk:
                raise SystemExit(f"{what} exited (code {proc.wait(5)}) before printing its path")
            buf += chunk
    return buf.split(b"\n", 1)[0].decode().strip()


def over_pty(cfg: RigConfig, n: int, kind: str) -> None:
    """The simulated rig in another process behind a pty: SLCAN (python-can's slcan) or the serial framing."""
    module, cls = {"slcan": ("slcan", "SlcanAttachment"), "serial": ("serial", "SerialAttachment")}[kind]
    try:
        importlib.import_module(f"sim_backend.attach.{module}")
    except ImportError:
        print(f"{kind} on a pty: sim_backend.attach.{module} not available, skipped")
        return
    code = SERVER.format(module=module, cls=cls)
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        path = first_line(proc, f"the {kind} simulator")
        if not path:
            raise SystemExit(f"the {kind} simulator printed an empty line instead of its pty path")
        if kind == "slcan":
            options = {"interface": "slcan", "channel": path, "options": {"sleep_after_open": 0}}
            bus = cfg.bus.model_copy(update={"can": cfg.bus.can.model_copy(update=options)})
        else:
            bus = cfg.bus.model_copy(update={"kind": "serial", "serial": SerialBusConfig(url=path)})
        cfg = cfg.model_copy(update={"bus": bus})
        with Rig(cfg, open_transport(cfg), clock=LockstepClock(cfg.timing)) as rig:
            rig.configure()
            rig.activate()
            run_cycles(rig, 200)
            label = "SLCAN" if kind == "slcan" else "serial framing"
            report(f"round trip, {label} on a pty, simulated rig (2 processes)", run_cycles(rig, n))
    finally:
        proc.stdin.close()
        proc.wait(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=5000)
    parser.add_argument("--section", choices=("all", "host-compute"), default="all")
    parser.add_argument("--controller", default="fs1")
    parser.add_argument("--supervisor", default="auto", help="the supervisor's core (host-compute section)")
    args = parser.parse_args()
    cfg = load_config()
    if args.section == "host-compute":  # one side of host_compute_side_by_side, in a process of its own
        host_compute(cfg, args.cycles, args.controller, args.supervisor)
        return
    with machine.around():
        host_cost(cfg, args.cycles)
        host_compute_side_by_side(args.cycles, args.controller)
        bus_per_frame(args.cycles)
        over_inproc(cfg, args.cycles)
        over_virtual(cfg, args.cycles)
        over_pty(cfg, args.cycles, "slcan")
        over_pty(cfg, args.cycles, "serial")


if __name__ == "__main__":
    main()

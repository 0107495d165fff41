"""Issue 23's signal matrix: every catchable signal, at each phase of a `rig run`, ends in the safe state.

Run: .venv/bin/python bench/signals.py [--repeat N] [--jobs J] [--hil]

Each case is a real `rig run` process (lockstep, or with --hil a `rig run --backend rig` beside a
`rig sim-serve --attach slcan`), sent a signal once its phase is reached (a state seen from outside,
never a time):
- start-up: the run folder's meta.yaml exists (the rig is made, configure or activate under way);
- loop: the record holds more than ROWS committed rows;
- storm: as loop, then STORM of the signal SPACING_S apart (the first stops the run, the rest land in
  the safe state, finish() or after);
- stopping: as loop, SIGUSR1 (the operator's e-stop) and at once a storm of the signal.
A case is safe when the run's last three sent frames in bus.log decode to zero torque on every slot,
brake_on and disable to every node; it is whole when stop.json (naming the check of a signal that came),
metrics.json and samples.csv exist and stderr holds no traceback.

Prints one line per signal and phase, `safe/whole of tried`, and the totals (the README quotes them).
tests/faults/test_signal_matrix.py loads this file for the same cases.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from firmware_protocol.codec import NmtCommand, decode  # noqa: E402
from rig.runlog.record import RecordFollower  # noqa: E402

CODE = "from rig.cli import entry; entry()"  # as the console script runs
SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2",
                                             "SIGPIPE", "SIGALRM", "SIGXCPU", "SIGXFSZ"))
PHASES = ("start-up", "loop", "storm", "stopping")
WAIT_S = 120.0  # bound on any wait for a run (imports and start-up of several runs on a loaded 2-core box)
ROWS = 50
STORM = 200
SPACING_S = 1e-4
DURATION_S = "20"  # long enough that every signal lands before the run would end by itself


def checks_for(sig: signal.Signals, phase: str) -> set[str]:
    """The checks stop.json may name: the signal's, or (stopping) the e-stop that went first."""
    own = {signal.SIGINT: "sigint", signal.SIGUSR1: "operator_estop"}.get(sig, sig.name.lower())
    return {own, "operator_estop"} if phase == "stopping" else {own}


def start_run(out: Path, config: Path | None = None, backend: str = "sim") -> subprocess.Popen:
    cmd = [sys.executable, "-c", CODE, "run", "--controller", "nom", "--duration", DURATION_S,
           "--backend", backend, "--out", str(out)]
    if config is not None:
        cmd += ["--config", str(config)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            env=env, cwd=out)


def wait_phase(proc: subprocess.Popen, out: Path, phase: str) -> Path:
    """The run's folder once the phase is reached (see the module's docstring)."""
    end = time.monotonic() + WAIT_S
    followers: dict[Path, RecordFollower] = {}
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"the run ended before {phase}: {proc.communicate()[1].decode()[-400:]}")
        for meta in out.glob("*/meta.yaml"):
            if phase == "start-up":
                return meta.parent
            record = meta.parent / "samples.bin"
            if record.exists():
                follower = followers.setdefault(record, RecordFollower(record))
                follower.poll()
                if follower.rows > ROWS:
                    return meta.parent
        time.sleep(0.002)
    proc.kill()
    raise RuntimeError(f"no {phase} within {WAIT_S} s")


def storm(pid: int, sig: int, n: int = STORM) -> int:
    """n of sig at SPACING_S; how many went out before the process was gone."""
    for i in range(n):
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            return i
        time.sleep(SPACING_S)
    return n


def act(proc: subprocess.Popen, sig: signal.Signals, phase: str) -> None:
    if phase in ("start-up", "loop"):
        proc.send_signal(sig)
    elif phase == "storm":
        storm(proc.pid, sig)
    else:
        proc.send_signal(signal.SIGUSR1)
        storm(proc.pid, sig)


def last_sent(bus_log: Path, n: int = 3) -> list:
    """The last n frames the host sent (candump -L lines ending in T), decoded."""
    sent = [line for line in bus_log.read_text(errors="replace").splitlines() if line.endswith(" T")]
    out = []
    for line in sent[-n:]:
        fid, data = line.split()[2].split("#")
        out.append(decode(int(fid, 16), bytes.fromhex(data)))
    return out


def is_safe_end(tail: list) -> bool:
    """Zero torque on every slot, then brake_on and disable to every node (target 0), in that order."""
    if [type(m).__name__ for m in tail] != ["TORQUE_CMD", "NMT", "NMT"]:
        return False
    torque, brake, disable = tail
    return (all(v == 0.0 for k, v in torque._asdict().items() if k.startswith("torque_"))
            and (brake.command, brake.target_node) == (NmtCommand.BRAKE_ON, 0)
            and (disable.command, disable.target_node) == (NmtCommand.DISABLE, 0))


@dataclass
class Verdict:
    sig: str
    phase: str
    code: int | None = None
    tail: list = field(default_factory=list)
    stop: dict | None = None
    files: bool = False
    err: str = ""
    checks: set[str] = field(default_factory=set)

    @property
    def safe(self) -> bool:
        return is_safe_end(self.tail)

    @property
    def whole(self) -> bool:
        return (self.stop is not None and self.stop.get("check") in self.checks and self.files
                and "Traceback" not in self.err)

    def line(self) -> str:
        stop = None if self.stop is None else self.stop.get("check")
        return (f"{self.sig} at {self.phase}: exit {self.code}, safe {self.safe}, stop.json check {stop}, "
                f"files {self.files}, stderr {self.err.strip()[-300:]!r}")


def case(sig: signal.Signals, phase: str, out: Path, config: Path | None = None,
         backend: str = "sim") -> Verdict:
    """One run, one signal at one phase; the verdict read from the run folder it left."""
    out.mkdir(parents=True, exist_ok=True)
    verdict = Verdict(sig.name, phase, checks=checks_for(sig, phase))
    proc = start_run(out, config, backend)
    try:
        folder = wait_phase(proc, out, phase)
        act(proc, sig, phase)
        _, err = proc.communicate(timeout=WAIT_S)
    except (RuntimeError, subprocess.TimeoutExpired) as exc:
        proc.kill()
        proc.communicate()
        verdict.err = str(exc)
        return verdict
    verdict.code, verdict.err = proc.returncode, err.decode(errors="replace")
    with contextlib.suppress(OSError, ValueError):
        verdict.tail = last_sent(folder / "bus.log")
    with contextlib.suppress(OSError, ValueError):
        verdict.stop = json.loads((folder / "stop.json").read_text())
    verdict.files = all((folder / name).is_file() for name in ("metrics.json", "samples.csv"))
    return verdict


def run_cases(cases: list[tuple[signal.Signals, str]], root: Path, jobs: int,
              config: Path | None = None, backend: str = "sim") -> list[Verdict]:
    with ThreadPoolExecutor(jobs) as pool:
        futures = [pool.submit(case, sig, phase, root / f"{phase}-{sig.name}-{i}", config, backend)
                   for i, (sig, phase) in enumerate(cases)]
        return [f.result() for f in futures]


# ---- a HIL pair: rig sim-serve --attach slcan, and the host's config for it -----------------------------

def _read_line(proc: subprocess.Popen, buf: list[bytes], prefix: str) -> str:
    fd, end = proc.stdout.fileno(), time.monotonic() + WAIT_S
    while True:
        text = b"".join(buf).decode(errors="replace")
        for line in text.splitlines():
            if line.startswith(prefix):
                return line
        left = end - time.monotonic()
        if left <= 0 or proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace") if proc.poll() is not None else ""
            raise RuntimeError(f"sim-serve printed no {prefix!r} line: {text} {err}")
        if select.select([fd], [], [], min(left, 0.5))[0]:
            buf.append(os.read(fd, 65536))


@contextlib.contextmanager
def hil_pair(tmp: Path) -> Iterator[tuple[Path, subprocess.Popen]]:
    """A running `rig sim-serve --attach slcan`; yields the host config that reaches it and the server
    (50 Hz: a wall-clock host across processes keeps that pace on a loaded 2-core machine)."""
    from rig.config import DEFAULT_CONFIG

    data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    data["timing"]["rate_hz"] = 50.0
    data["safety"].update(overrun_cycles=10, overrun_window=[40, 50])
    for joint in data["joints"]:  # longer than safety.missing_cycles at 50 Hz (the config's own rule)
        joint["motor"]["watchdog_s"] = 0.5
    serve_cfg = tmp / "serve.yaml"
    serve_cfg.write_text(yaml.safe_dump(data))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    server = subprocess.Popen([sys.executable, "-c", CODE, "sim-serve", "--attach", "slcan", "--config",
                               str(serve_cfg)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        out: list[bytes] = []
        _read_line(server, out, "# running")
        text = b"".join(out).decode()
        block = text.split("# bus keys for a rig config:\n", 1)[1].split("\n# ", 1)[0]
        host = copy.deepcopy(data)
        host["bus"] = yaml.safe_load(block)["bus"]
        host_cfg = tmp / "host.yaml"
        host_cfg.write_text(yaml.safe_dump(host))
        yield host_cfg, server
    finally:
        with contextlib.suppress(ProcessLookupError):
            server.send_signal(signal.SIGTERM)
        try:
            server.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            server.kill()
            server.communicate()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="cases per signal and phase (default 1)")
    ap.add_argument("--jobs", type=int, default=4, help="runs at once (default 4)")
    ap.add_argument("--hil", action="store_true", help="also each signal at loop and storm in a HIL pair")
    args = ap.parse_args()
    cases = [(sig, phase) for phase in PHASES for sig in SIGNALS for _ in range(args.repeat)]
    with tempfile.TemporaryDirectory() as tmp:
        verdicts = run_cases(cases, Path(tmp), args.jobs)
        if args.hil:
            with hil_pair(Path(tmp)) as (host_cfg, _):  # one host at a time: sim-serve serves one
                hil = [(sig, phase) for phase in ("loop", "storm") for sig in SIGNALS]
                verdicts += [case(sig, phase, Path(tmp) / f"hil-{phase}-{sig.name}-{i}", host_cfg, "rig")
                             for i, (sig, phase) in enumerate(hil)]
    rows: dict[tuple[str, str], list[Verdict]] = {}
    for i, v in enumerate(verdicts):
        kind = "hil" if i >= len(cases) else "lockstep"
        rows.setdefault((kind, v.phase), []).append(v)
    for (kind, phase), vs in rows.items():
        safe = sum(v.safe for v in vs)
        whole = sum(v.safe and v.whole for v in vs)
        print(f"{kind:8s} {phase:9s} safe {safe}/{len(vs)}  safe+stop.json+files {whole}/{len(vs)}")
        for v in vs:
            if not (v.safe and v.whole):
                print("    " + v.line())
    safe = sum(v.safe for v in verdicts)
    whole = sum(v.safe and v.whole for v in verdicts)
    print(f"total    safe {safe}/{len(verdicts)}  safe+stop.json+files {whole}/{len(verdicts)}")
    return 0 if whole == len(verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())

"""Issue 12's measure: what the hardening refuses, survives and leaves safe, counted in one run.

Run: .venv/bin/python bench/hardening.py [--duration S] [--quick]

Prints four counts (the README's safety section quotes them):
- configs: every leaf of configs/uarm.yaml mutated (NaN, +inf, -inf, a wrong type, out of range, huge):
  tried / refused with a ConfigError naming the key path / accepted and run / unexpected exceptions;
- hostile inputs: YAML files (binary, Latin-1, NUL, deep nesting, alias bomb, oversized, /dev/zero), bad
  command-line arguments, damaged samples.csv: tried / unexpected exceptions (a traceback);
- faults: one embedded-sim run per fault that must stop the rig: tried / detected (a named trip) / safe
  state asserted on the drives' own received frames (zero torque, brake on, disable; for bus-off, which
  lets no frame through, the drives' own watchdogs braked and disabled them);
- SIGKILL: `rig run` killed mid-run: rows kept (its record exported to samples.csv), rows lost (gaps or a
  torn row), and completed cycles whose SYNC is missing from bus.log.
The mutation generator is shared with tests/config/test_fuzz.py, which enforces the same rule per leaf.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import math
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
HUGE_TEXT = "x" * 100_000


def leaves(data: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every leaf's path in a parsed YAML document (mapping keys and sequence indices)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from leaves(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from leaves(v, (*prefix, i))
    else:
        yield prefix


def mutations(value: Any) -> list[tuple[str, Any]]:
    """(label, value) for one leaf: NaN, +-inf, a wrong type, out of range, huge."""
    out: list[tuple[str, Any]] = [("nan", math.nan), ("+inf", math.inf), ("-inf", -math.inf)]
    if isinstance(value, bool):
        out += [("wrong type", "yes"), ("out of range", 2), ("huge", 10**30)]
    elif isinstance(value, int | float):
        out += [("wrong type", str(value)), ("bool", True), ("out of range", -abs(value) * 10 - 1),
                ("huge", 10**30 if isinstance(value, int) else 1e300)]
    elif isinstance(value, str):
        out += [("wrong type", 7), ("out of range", "no-such-" + value), ("huge", HUGE_TEXT)]
    else:  # null: an optional key
        out += [("wrong type", "x"), ("out of range", -1.0), ("huge", 1e300)]
    return out


def set_path(data: dict, path: tuple, value: Any) -> dict:
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def dotted(path: tuple) -> str:
    return ".".join(str(p) for p in path)


def names_key(msg: str, path: tuple) -> bool:
    """The refusal names the mutated key: its path, or its section's path and its own name."""
    if dotted(path) in msg:
        return True
    for cut in range(len(path) - 1, 0, -1):  # a section's validator: "joints.0: position_limits_deg ..."
        if dotted(path[:cut]) in msg and str(path[cut]) in msg:
            return True
    return False


@contextlib.contextmanager
def captured_sims() -> Iterator[list]:
    """The embedded simulated rigs run_experiment attaches, kept to look at the drives afterwards."""
    import sim_backend.attach.inproc as inproc

    seen: list = []
    original = inproc.inproc_sim

    @contextlib.contextmanager
    def capture(cfg, **kwargs):
        with original(cfg, **kwargs) as sim:
            seen.append(sim)
            yield sim

    inproc.inproc_sim = capture
    try:
        yield seen
    finally:
        inproc.inproc_sim = original


def drives_safe(sim) -> bool:
    """Every simulated drive braked, disabled, applying no torque."""
    with sim.lock:
        return all(j.brake and not j.enabled and j.torque == 0.0 for j in sim.rig.joints)


def try_config(raw: dict, path: tuple, value: Any, out: Path, duration: float,
               channel: str) -> tuple[str, str]:
    """(outcome, text): refused (msg), ran (stop line), bad refusal (msg), unsafe (line), unexpected."""
    from rig.config import ConfigError
    from rig.experiment.runner import run_experiment
    from rig.loading import config_from_dict

    data = set_path(raw, path, value)
    data.setdefault("bus", {}).setdefault("can", {})["channel"] = channel
    try:
        cfg = config_from_dict(data, "fuzz.yaml")
    except ConfigError as exc:
        msg = str(exc)
        ok = names_key(msg, path) and "Traceback" not in msg and len(msg) < 4000
        return ("refused" if ok else "bad refusal"), msg
    except Exception as exc:  # noqa: BLE001 - what the measure counts
        return "unexpected", f"{type(exc).__name__}: {exc}"[:300]
    try:
        with captured_sims() as sims:
            result = run_experiment(cfg, controller="nom", out=out, duration=duration)
    except Exception as exc:  # noqa: BLE001
        return "unexpected", f"run: {type(exc).__name__}: {exc}"[:300]
    line = result.stop.line()
    if result.stop.check == "exception":
        return "unexpected", line
    if not sims or not all(drives_safe(s) for s in sims):
        return "unsafe", line
    return "ran", line


def measure_configs(duration: float, quick: bool) -> dict[str, int]:
    from rig.config import DEFAULT_CONFIG

    raw = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    counts: dict[str, int] = {}
    problems: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        k = 0
        for path in leaves(raw):
            if path[:2] == ("bus", "can") and path[-1] in ("interface", "channel"):
                continue  # where the embedded sim's bus is: a fuzzed name is another bus, not a config error
            for label, value in mutations(_get(raw, path)):
                if quick and label not in ("nan", "huge"):
                    continue
                k += 1
                outcome, text = try_config(raw, path, value, Path(tmp), duration, f"fuzz-{k}")
                counts[outcome] = counts.get(outcome, 0) + 1
                if outcome not in ("refused", "ran"):
                    problems.append(f"{dotted(path)} = {label}: {outcome}: {text[:200]}")
    counts["tried"] = sum(counts.values())
    for p in problems:
        print("  problem:", p)
    return counts


def _get(data: Any, path: tuple) -> Any:
    for key in path:
        data = data[key]
    return data


def measure_hostile() -> tuple[int, int]:
    """(tried, unexpected): hostile files through each reader, bad arguments, damaged samples."""
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from rig.cli import main
    from rig.experiment.row import columns

    bomb = 'a: &a ["l","l","l","l","l","l","l","l","l"]\n' + "".join(
        f"{c}: &{c} [" + ",".join(["*" + p] * 9) + "]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    files = [b"\x89PNG\x00\x01" * 50, "name: Müller\n".encode("latin-1"), b"a: b\x00c\n", b"[" * 100_000,
             bomb.encode(), b"# " + b"x" * (1 << 20), b"name: " + b"y" * 50_000, b"", b"- 1\n- 2\n",
             b"arm: {links: [" * 30]
    header = ",".join(c.name for c in columns(3))
    row = ",".join(["0.5"] * len(columns(3)))
    samples = [f"{header}\n{row}\n{row[:-3]}x\n{row}\n".encode(), f"{header}\n0.5\n".encode(), b"",
               b"\xff\xfe\x00", b"a,b\n1,2\n"]
    tried = unexpected = 0
    with tempfile.TemporaryDirectory() as tmp:
        cases: list[list[str]] = []
        for i, blob in enumerate(files):
            p = Path(tmp) / f"f{i}.yaml"
            p.write_bytes(blob)
            cases += [["bus-load", "--config", str(p)],
                      ["calibrate", "--plan", str(p), "--recording", str(p)],
                      ["calibrate", "--plan", str(ROOT / "configs/loadplans/uarm-basic.yaml"), "--recording",
                       str(p)]]
        cases.append(["bus-load", "--config", "/dev/zero"])
        for i, blob in enumerate(samples):
            d = Path(tmp) / f"run{i}"
            d.mkdir()
            (d / "samples.csv").write_bytes(blob)
            cases.append(["plot", str(d)])
        cases += [["run", "--seed", "-1"], ["run", "--out", ""], ["run", "--duration", "nan"],
                  ["run", "--out", tmp, "--fault", "sensor_stuck:channel=1,value=99999999"],
                  ["run", "--out", tmp, "--fault", "silent:node=true"],
                  ["run", "--fault", "drop:rate=1,rate=0"],
                  ["sim-serve", "--attach", "socketcand", "--port", "70000"],
                  ["sim-serve", "--attach", "slcan", "--port", "-1"]]
        for argv in cases:
            tried += 1
            err = io.StringIO()
            try:
                with redirect_stderr(err), redirect_stdout(io.StringIO()):
                    code = main(argv)
            except BaseException as exc:  # noqa: BLE001 - a traceback is what this counts
                unexpected += 1
                print(f"  unexpected: {argv}: {type(exc).__name__}: {exc}"[:300])
                continue
            if code != 2 or "Traceback" in err.getvalue():
                unexpected += 1
                print(f"  unexpected: {argv}: exit {code}: {err.getvalue()[:200]}")
    return tried, unexpected


FAULTS = [  # each must stop the rig: (fault, the check that must name it)
    ("silent:node=joint1,after=0.2", "frames_missing"), ("silent:node=joint2,after=0.2", "frames_missing"),
    ("silent:node=joint3,after=0.2", "frames_missing"), ("silent:node=daq,after=0.2", "frames_missing"),
    ("drop:rate=1,frame=ENC_STATE,after=0.2", "frames_missing"), ("drop:rate=1,frame=DAQ_A,after=0.2",
                                                                   "frames_missing"),
    ("delay:cycles=8,frame=ENC_STATE,after=0.2", "frames_missing"), ("bus_off:after=0.2", "frames_missing"),
    ("drive_fault:node=joint1,after=0.2", "node_fault"), ("drive_fault:node=joint3,code=encoder,after=0.2",
                                                          "node_fault"),
    ("estop:node=joint2,after=0.2", "estop_frame"), ("estop:node=daq,source=limit_switch,after=0.2",
                                                     "estop_frame"),
    ("sensor_saturated:channel=2,after=0.2", "sensor_saturated"), ("sensor_stuck:channel=4,after=0.2",
                                                                   "sensor_frozen"),
    ("encoder_jump:node=joint2,counts=200000,after=0.2", None), ("drop:rate=1,frame=HEARTBEAT,after=0.2",
                                                                 "heartbeat_lost"),
]


def measure_faults() -> tuple[int, int, int]:
    from firmware_protocol.codec import NmtCommand, decode, encode, messages
    from rig.experiment.runner import run_experiment
    from rig.loading import load_config, with_faults

    base = load_config()
    base = base.model_copy(update={"timing": base.timing.model_copy(update={"lockstep_timeout_s": 0.05})})
    tried = detected = safe = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, (fault, check) in enumerate(FAULTS):
            cfg = base.model_copy(update={"bus": base.bus.model_copy(update={
                "can": base.bus.can.model_copy(update={"channel": f"bench-fault-{i}"})})})
            tried += 1
            with captured_sims() as sims:
                result = run_experiment(with_faults(cfg, [fault]), controller="nom", out=tmp, duration=1.0)
            ok = not result.stop.ok and result.stop.check not in (None, "exception")
            ok = ok and (check is None or result.stop.check == check)
            detected += ok
            with sims[0].lock:
                tail = [decode(fid, data) for _, fid, data in list(sims[0].rig.faults.received)[-3:]]
            names = [type(m).__name__ for m in tail]
            is_safe = (names == ["TORQUE_CMD", "NMT", "NMT"]
                       and all(v == 0.0 for k, v in tail[0]._asdict().items() if k.startswith("torque_"))
                       and tail[1].command == NmtCommand.BRAKE_ON and tail[2].command == NmtCommand.DISABLE)
            if fault.startswith("bus_off"):  # nothing reaches the drives: their own watchdogs must act
                with sims[0].lock:  # simulated time runs on SYNC: let the drives' clocks run watchdog_s on
                    rig = sims[0].rig
                    for k in range(max(j.watchdog_periods for j in rig.joints)):
                        rig.handle(*encode(messages.SYNC(counter=k % 16)))
                    is_safe = all(j.watchdog_tripped for j in rig.joints)
                is_safe = is_safe and drives_safe(sims[0])
            safe += is_safe
            if not (ok and is_safe):
                print(f"  fault {fault}: {result.stop.line()} safe={is_safe}")
    return tried, detected, safe


def measure_sigkill(rows: int = 500) -> tuple[int, int, int, int]:
    """(rows kept, rows lost, trace lines, completed cycles without their SYNC in bus.log) of a SIGKILLed
    run, its CSV made afterwards by `rig export` as a user would."""
    from rig.cli import main as rig_main
    from rig.runlog import read_samples
    from rig.runlog.export import RECORD
    from rig.runlog.record import RecordFollower

    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen([sys.executable, "-c", code, "run", "--controller", "nom", "--duration", "20",
                                 "--out", tmp], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                stdin=subprocess.DEVNULL, cwd=ROOT)
        end = time.monotonic() + 120
        folder, followers = None, {}
        while time.monotonic() < end and folder is None:
            for record in Path(tmp).glob(f"*/{RECORD}"):
                follower = followers.setdefault(record, RecordFollower(record))
                follower.poll()
                if follower.rows > rows:
                    folder = record.parent
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
        if folder is None:
            raise SystemExit("the run wrote too few rows within 120 s")
        if rig_main(["export", str(folder)]) != 0:
            raise SystemExit(f"rig export {folder} failed")
        cols = read_samples(folder / "samples.csv")
        n = len(cols["cycle"])
        lost = int(n - 1 - cols["cycle"][-1]) if n else 0  # a gap shows as a last cycle beyond n - 1
        lost += sum(1 for c, k in zip(cols["cycle"], range(n), strict=True) if c != k)
        trace = (folder / "bus.log").read_text(encoding="ascii").splitlines()
        syncs = sum(1 for line in trace if " 080#" in line and line.endswith(" T"))
        trace_lost = max(0, n - syncs)  # each completed cycle sent one SYNC, committed with the cycle
        return n, lost, len(trace), trace_lost


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=float, default=0.05, help="s each accepted fuzzed config runs")
    p.add_argument("--quick", action="store_true", help="only the NaN and huge mutations")
    args = p.parse_args()
    from rig.cli.args import one_line_stderr

    one_line_stderr()  # as the commands do: the HAL's FAULT/ESTOP warnings are in the stop lines
    print(f"python {sys.version.split()[0]}")
    t0 = time.perf_counter()
    c = measure_configs(args.duration, args.quick)
    print(f"configs: {c['tried']} tried, {c.get('refused', 0)} refused naming the key path, "
          f"{c.get('ran', 0)} accepted and ran (safe state at the end), {c.get('bad refusal', 0)} refused "
          f"without the key, {c.get('unsafe', 0)} unsafe, {c.get('unexpected', 0)} unexpected exceptions "
          f"({time.perf_counter() - t0:.0f} s)")
    tried, unexpected = measure_hostile()
    print(f"hostile inputs: {tried} tried (files, arguments, samples), {unexpected} unexpected exceptions")
    tried, detected, safe = measure_faults()
    print(f"faults: {tried} tried, {detected} detected by the named check, {safe} with the safe state on the "
          "drives' received frames")
    n, lost, lines, trace_lost = measure_sigkill()
    print(f"SIGKILL: {n} rows in samples.csv (rig export of samples.bin), {lost} lost; {lines} bus.log "
          f"lines, {trace_lost} completed cycles without their SYNC in it")
    return 0


if __name__ == "__main__":
    sys.exit(main())

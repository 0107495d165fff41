"""Hardware-in-the-loop across processes at 1 kHz: `rig run --backend rig` against `rig sim-serve`.

    .venv/bin/python bench/hil.py [--attach serial socketcand slcan] [--runs 2] [--duration 4]

For each attachment: one `rig sim-serve` process, then `--runs` host runs in a row against it (the
server resets its plant and nodes for each new host), each the whole experiment paced by the wall
clock. Prints per run whether it completed, the stop line, the cycles, the overruns (count and share),
the cycle-start lateness p50/p99 and the missing frames, read from the run's metrics.json.
The machine figure (`python -m timeit "sum(range(1000))"`) is printed first: these numbers move with load.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

NAN = float("nan")
RIG = str(Path(sys.executable).parent / "rig")  # the venv's console script
START_TIMEOUT_S = 30.0
RUN_TIMEOUT_S = 120.0


def machine_figure() -> str:
    out = subprocess.run([sys.executable, "-m", "timeit", "sum(range(1000))"], capture_output=True,
                         text=True, timeout=120)
    return out.stdout.strip()


def serve(kind: str) -> tuple[subprocess.Popen, dict]:
    """Start `rig sim-serve --attach kind`; return it and the bus keys it printed."""
    proc = subprocess.Popen([RIG, "sim-serve", "--attach", kind], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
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
        raise SystemExit(f"sim-serve --attach {kind} did not start: {text}")
    body = [ln for ln in text.splitlines(keepends=True) if not ln.startswith(("#", "sim-serve", "connect"))]
    return proc, yaml.safe_load("".join(body))


def host_config(keys: dict, folder: Path, rate_hz: float) -> Path:
    data = yaml.safe_load(Path("configs/uarm.yaml").read_text(encoding="utf-8"))
    data["bus"].update(keys["bus"])
    data["timing"]["rate_hz"] = rate_hz
    path = folder / "hil.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def one_run(cfg: Path, out: Path, duration: float) -> dict:
    before = set(out.glob("*")) if out.exists() else set()
    proc = subprocess.run([RIG, "run", "--backend", "rig", "--config", str(cfg),
                           "--out", str(out), "--duration", str(duration)], capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S)
    (folder,) = set(out.glob("*")) - before
    metrics = json.loads((folder / "metrics.json").read_text())
    stop = json.loads((folder / "stop.json").read_text())
    return {"code": proc.returncode, "stop": stop["message"], **metrics}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--attach", nargs="+", default=["serial", "socketcand", "slcan"])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--rate", type=float, default=1000.0, help="control rate, Hz (the rig's is 1000)")
    args = parser.parse_args()
    os.chdir(Path(__file__).resolve().parent.parent)
    print(f"machine: timeit sum(range(1000)): {machine_figure()}; control rate {args.rate:g} Hz")
    print(f"{'attach':<11} {'run':>3} {'ok':>3} {'cycles':>6} {'overruns':>9} {'share':>7} {'late p50':>9} "
          f"{'late p99':>9} {'missing':>7}  stop")
    for kind in args.attach:
        proc, keys = serve(kind)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                cfg = host_config(keys, Path(tmp), args.rate)
                for i in range(args.runs):
                    m = one_run(cfg, Path(tmp) / "runs", args.duration)
                    print(f"{kind:<11} {i + 1:>3} {'yes' if m['code'] == 0 else 'no':>3} {m['cycles']:>6} "
                          f"{m.get('overruns', 0):>9} {m.get('overrun_fraction', 0):>7.2%} "
                          f"{m.get('late_us_p50', NAN):>7.0f}µs {m.get('late_us_p99', NAN):>7.0f}µs "
                          f"{m.get('missing_frames', 0):>7}  {m['stop']}", flush=True)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


if __name__ == "__main__":
    main()

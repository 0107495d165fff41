"""How fast the command line answers: `rig --help`, `rig run --help` and a whole `rig run` of the 4 s
experiment (lockstep, the default config), each in a process of its own as a user starts it.

Run: .venv/bin/python bench/cli.py [--repeats N] [--outputs LIST]

Prints the median CPU time (user + system of the child) and wall time of each, over N runs after one
warm-up (which fills the catalogue cache and writes the .pyc files an installed package has: the
environment's PYTHONDONTWRITEBYTECODE is dropped for the children). Goals (issue 25 item 4): help
<= 0.15 s of CPU, a whole run <= 0.6 s wall in the machine's fast state; the machine figure
(bench/machine.py) is printed before and after, since this VM's speed moves by up to 1.8x.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import machine

ROOT = Path(__file__).resolve().parents[1]


def _one(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(CPU s, wall s) of one `rig ARGV` in a fresh interpreter."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from rig.cli import main; sys.exit(main())", *argv],
                   env=env, cwd=ROOT, stdout=subprocess.DEVNULL, check=True, timeout=120)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--outputs", help="rig run --outputs for the whole run (default: the config's)")
    a = ap.parse_args()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    with tempfile.TemporaryDirectory() as out, machine.around():
        run = ["run", "--out", out] + (["--outputs", a.outputs] if a.outputs else [])
        cases = {"rig --help": ["--help"], "rig run --help": ["run", "--help"], "rig " + " ".join(run): run}
        for argv in cases.values():
            _one(argv, env)  # warm-up
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
        for _ in range(a.repeats):  # taking turns: each case sees the same minutes of the machine
            for name, argv in cases.items():
                times[name].append(_one(argv, env))
        print(f"{'command':<40} {'CPU s':>7} {'wall s':>7}   (median of {a.repeats})")
        for name, got in times.items():
            cpu = statistics.median(c for c, _ in got)
            wall = statistics.median(w for _, w in got)
            print(f"{name.replace(out, 'TMP'):<40} {cpu:7.3f} {wall:7.3f}")


if __name__ == "__main__":
    main()

"""Instructions per lockstep cycle, counted by callgrind: a figure the machine's state does not move.

    .venv/bin/python bench/instructions.py [--cycles 2000] [--controller fs1] [--only compiled]

The timing benches on this shared 2-core machine move by up to 1.8x with the VM's state; an instruction
count does not. Each side runs the Section 7 experiment twice under callgrind, for 0.1 s and for 0.1 s
plus `--cycles` cycles; the difference divided by the cycles is one whole lockstep cycle (host, simulated
rig, record, trace), with everything a run does once (imports, folder, CSV) cancelled out. Compiled,
compiled with the supervisor's Python checks alone (no screen: what the screen saves), and the Python
fallback (UARM_PURE_PYTHON=1) are printed side by side. The count still differs by about +-6 k a cycle
between two runs of 2000 cycles (under valgrind's slowdown lockstep's wall-clock deadline is reached and
the HAL takes another path): compare two builds at 2000 cycles, twice each. Instructions are not time (a
cache miss costs more than an add), but fewer of them for the same work is less work. About ten minutes
for the three sides at 2000 cycles here. Needs valgrind on PATH; prints why and exits 0 when it is not
there.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

RUN = """
import sys, tempfile
from rig.loading import load_config
from rig.experiment import runner
from rig.safety import Supervisor
cfg = load_config()
runner.Supervisor = lambda c: Supervisor(c, core=sys.argv[3])
r = runner.run_experiment(cfg, controller=sys.argv[1], out=tempfile.mkdtemp(), duration=float(sys.argv[2]))
assert r.stop.ok, r.stop.reason
"""
BASE_S = 0.1
# One string hash for every run: with a random one each process's start-up (imports, dicts, sets) took
# up to ~20 M instructions more or less than the last, which the difference of two runs of ~2.5 G each
# divided by 400 cycles made +-50 k a cycle.
SAME = {"PYTHONHASHSEED": "0"}
TIMEOUT_S = 1800  # one callgrind run of the fallback for 2000 cycles takes about five minutes here


def collected(controller: str, duration: float, env: dict[str, str], supervisor: str) -> int:
    """Instructions callgrind counted for one whole process running the experiment for `duration` s."""
    with tempfile.TemporaryDirectory() as tmp:
        script = os.path.join(tmp, "run.py")
        with open(script, "w", encoding="utf-8") as f:
            f.write(RUN)
        proc = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={os.path.join(tmp, 'cg.out')}",
             sys.executable, script, controller, repr(duration), supervisor],
            capture_output=True, text=True, timeout=TIMEOUT_S, env={**os.environ, **SAME, **env})
    found = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
    if proc.returncode != 0 or found is None:
        raise SystemExit(f"callgrind run failed ({duration} s): {proc.stderr.strip()[-400:]}")
    return int(found.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2000)
    parser.add_argument("--controller", default="fs1")
    parser.add_argument("--only", choices=("compiled", "no screen", "fallback"), help="one side alone")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        print("valgrind is not installed: no instruction counts (apt install valgrind)")
        return
    from rig.loading import load_config

    rate = load_config().timing.rate_hz
    extra_s = args.cycles / rate
    print(f"instructions per lockstep cycle, {args.controller.upper()}, callgrind, "
          f"({BASE_S} s + {args.cycles} cycles) - ({BASE_S} s)")
    results = {}
    rows = (("compiled", {}, "auto"), ("no screen", {}, "python"),
            ("fallback", {"UARM_PURE_PYTHON": "1"}, "auto"))
    for label, env, supervisor in rows:
        if args.only and label != args.only:
            continue
        base = collected(args.controller, BASE_S, env, supervisor)
        longer = collected(args.controller, BASE_S + extra_s, env, supervisor)
        results[label] = per_cycle = (longer - base) / args.cycles
        print(f"  {label:<9} {per_cycle:12,.0f} instructions a cycle   (one run of {BASE_S} s: {base:,})",
              flush=True)
    if len(results) == len(rows):
        print(f"  no screen / compiled {results['no screen'] / results['compiled']:.2f}x, "
              f"fallback / compiled {results['fallback'] / results['compiled']:.2f}x")


if __name__ == "__main__":
    main()

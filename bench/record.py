"""What appending one row of the sample record costs: the shared mapping beside one write(2) a row.

    .venv/bin/python bench/record.py [--rows N] [--repeats R]

RecordWriter stores each row in a MAP_SHARED mapping of samples.bin (no system call), by rig._ctext's
store_row when it is built and by two struct pack_into otherwise; the record used to hand each row to
the kernel with one os.write. All three are timed here on the runner's row (80 floats),
in the same directory, interleaved repeat by repeat so that the machine's load slows both alike.
Prints the median µs a row and the ratio, with the machine figure beside them.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import struct
import tempfile
import time

import machine

from firmware_protocol import cores
from rig.experiment import row as rowmod
from rig.runlog.record import COMMIT_KEY, RecordWriter


def mapped(path: str, columns, rows: list[list[float]], core: str) -> float:
    with RecordWriter(path, columns, rows_hint=len(rows), core=core) as w:
        append = w.append
        t0 = time.perf_counter()
        for r in rows:
            append(r)
        return (time.perf_counter() - t0) / len(rows) * 1e6


def written(path: str, columns, rows: list[list[float]]) -> float:
    """The previous hot path: pack the row and its commit word, one write(2) on an O_APPEND file."""
    pack = struct.Struct(f"<{len(columns)}dQ").pack
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
    try:
        t0 = time.perf_counter()
        for k, r in enumerate(rows):
            os.write(fd, pack(*r, k ^ COMMIT_KEY))
        return (time.perf_counter() - t0) / len(rows) * 1e6
    finally:
        os.close(fd)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=4001)  # one 4 s run at 1 kHz
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    columns = rowmod.columns(3)
    rows = [[0.001 * k + j for j in range(len(columns))] for k in range(args.rows)]
    times: dict[str, list[float]] = {"mapped, compiled": [], "mapped, Python": [], "write(2)": []}
    with tempfile.TemporaryDirectory(dir=os.getcwd()) as tmp:  # the disk a run folder is on
        for i in range(args.repeats):
            times["mapped, compiled"].append(mapped(os.path.join(tmp, f"c{i}.bin"), columns, rows, "auto"))
            times["mapped, Python"].append(mapped(os.path.join(tmp, f"p{i}.bin"), columns, rows, "python"))
            times["write(2)"].append(written(os.path.join(tmp, f"w{i}.bin"), columns, rows))
    print(f"python {platform.python_version()}, {len(columns)} columns, {args.rows} rows x {args.repeats} "
          f"repeats; machine: {machine.line()}")
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, v in med.items():
        print(f"{'append a row, ' + k:<30} median {v:6.2f} µs")
    print(f"{'store_row is':<30} {cores.automatic('text')}")
    for k in ("mapped, compiled", "mapped, Python"):
        print(f"{'write(2) / ' + k:<30} {med['write(2)'] / med[k]:6.2f}x")


if __name__ == "__main__":
    main()

"""Argument types checked when the command line is parsed: a bad value is one line and exit 2, before
anything is loaded, opened or moved. argparse turns each ArgumentTypeError into
`rig CMD: error: argument --x: ...`; OneLineParser prints that line alone (no usage block)."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from typing import NoReturn

from rig.names import FAULT_KINDS, OUTPUTS

SEED_MAX = (1 << 64) - 1  # numpy's SeedSequence takes any non-negative int; the config caps it here too


class OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def one_line_stderr() -> None:
    """Log records of the rig package: errors as one line each, warnings not at all.

    The HAL logs each FAULT or ESTOP frame it receives as a warning; with no handler Python's last-resort
    one printed them beside the stop line, which already names the fault (and bus.log keeps every frame).
    """
    logger = logging.getLogger("rig")
    if not any(isinstance(h, _Stderr) for h in logger.handlers):
        handler = _Stderr()
        handler.setLevel(logging.ERROR)
        handler.setFormatter(logging.Formatter("rig: error: %(message)s"))
        logger.addHandler(handler)


class _Stderr(logging.StreamHandler):
    """A handler on whatever sys.stderr is when a record comes (a redirected or replaced one too)."""

    def emit(self, record: logging.LogRecord) -> None:
        self.stream = sys.stderr
        super().emit(record)


def _int(text: str) -> int:
    try:
        return int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def seed(text: str) -> int:
    value = _int(text)
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"{value} is not a seed: expected 0 .. 2**64 - 1")
    return value


def port(text: str) -> int:
    value = _int(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a TCP port: expected 0 .. 65535 (0: any free)")
    return value


def positive_int(text: str) -> int:
    value = _int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def realtime_priority(text: str) -> int:
    from rig.realtime import PRIORITY_MAX, PRIORITY_MIN

    value = _int(text)
    if not PRIORITY_MIN <= value <= PRIORITY_MAX:
        raise argparse.ArgumentTypeError(f"{value} is not a SCHED_FIFO priority: expected "
                                         f"{PRIORITY_MIN} .. {PRIORITY_MAX}")
    return value


def cpu(text: str) -> int:
    value = _int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is not a CPU number: expected 0 or more")
    return value


def positive_float(text: str) -> float:
    value = _float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number > 0")
    return value


def duration(text: str) -> float:
    """Seconds to run: > 0 and at most DURATION_MAX_S (a day), refused here before any folder is made."""
    from rig.runlog.space import DURATION_MAX_S

    value = positive_float(text)
    if value > DURATION_MAX_S:
        raise argparse.ArgumentTypeError(f"{text!r} s is beyond the longest run, {DURATION_MAX_S:g} s "
                                         "(a day)")
    return value


def path(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path (it would mean the working directory)")
    if "\x00" in text:
        raise argparse.ArgumentTypeError("a path with a NUL byte")
    return text


def fault(text: str) -> str:
    """`KIND[:KEY=VALUE,...]`: a known kind, KEY=VALUE items, no key twice. The values are checked with the
    config (node names, ranges), in rig.loading."""
    from rig.config.faults import parse_fault_arg

    kind, _, rest = text.partition(":")
    if kind.strip() not in FAULT_KINDS:
        raise argparse.ArgumentTypeError(
            f"{text!r}: unknown kind {kind.strip()!r}; expected one of {', '.join(FAULT_KINDS)}")
    try:
        parse_fault_arg(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--fault ")) from None
    return text


def outputs(text: str) -> tuple[str, ...]:
    """`--outputs csv,mat,trace,figures` (any of them, comma-separated) or `none`: the record alone."""
    if text.strip().lower() == "none":
        return ()
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in OUTPUTS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected a comma-separated list of {', '.join(OUTPUTS)}, or none")
    if len(set(names)) < len(names):
        raise argparse.ArgumentTypeError(f"{text!r}: an output named twice")
    return tuple(names)


def add_rig_target(p: argparse.ArgumentParser) -> None:
    """--config, --backend (the real rig by default) and --seed: the bring-up commands' shared options
    (rig home, rig jog, rig tare), which act on the rig `rig run --backend rig` would open."""
    p.add_argument("--config", type=path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--backend", choices=("sim", "rig"), default="rig",
                   help="rig: the configured bus (default); sim: a simulated rig in this process")
    p.add_argument("--seed", type=seed, help="seed of the simulated rig's noise (default: the config's)")

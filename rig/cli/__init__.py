"""The `rig` command: one subcommand a module, registered in `COMMANDS`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# name -> (module under rig.cli, help). Each module defines add_arguments(parser) and run(args) -> int.
COMMANDS: dict[str, tuple[str, str]] = {
    "bus-load": ("busload", "print the CAN bit budget of one control cycle"),
    "protocol": ("protocol", "firmware protocol tools (C source for the microcontrollers)"),
    "run": ("run", "run the Section 7 experiment under one controller"),
    "compare": ("compare", "run all five controllers and print Table 4 beside the paper's"),
    "plot": ("plot", "draw Figures 9-12 of a run folder as PNG, PDF or SVG"),
    "export": ("export", "write a run folder's samples.csv and samples.mat from its record (a killed run), "
                         "or with --mcap FILE the run as MCAP for Foxglove"),
    "urdf": ("urdf", "write the configured arm as a URDF (for Foxglove's 3D panel and URDF tools)"),
    "calibrate": ("calibrate", "calibrate the force/moment sensor: 6x6 matrix and bias from a load plan"),
    "monitor": ("monitor", "a live dashboard beside a run (its folder as it grows) or of the bus (--bus)"),
    "sim-serve": ("sim_serve", "run the simulated rig as its own process behind a pty or 127.0.0.1"),
    "sweep": ("sweep", "a campaign of runs on Dask (controllers x plants x seeds), results in SQLite"),
    "doctor": ("doctor", "check that this host is ready for the 1 kHz loop (kernel, rights, bus, timing)"),
    "tune": ("tune", "tune a controller's gains with Optuna over sampled plants, on Dask"),
    "runs": ("runs", "rig runs prune: remove old run folders by count or age (a dry run unless --yes)"),
    "home": ("home", "zero the encoders with the arm held still at a known pose (writes homing.zero_file)"),
    "tare": ("tare", "zero the force sensor with the tip free of load (the bias in sensor.calibration)"),
    "jog": ("jog", "move the tip along the rule to a mark (start, end, mm), the supervisor active"),
    "config": ("config", "rig config show: the resolved config (its base: files merged, every default)"),
    "excite": ("excite", "design an excitation and run it in free space under joint tracking (a run folder)"),
    "identify": ("identify", "identify the arm's dynamics from run folders: identified.yaml, a report PNG"),
    "twin": ("twin", "a recorded run again on the simulated rig with the identified plant, Table 4 beside"),
}


class _Version(argparse.Action):
    """--version, computed when asked for: it looks up which compiled cores are built."""

    def __call__(self, parser: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
        from importlib import metadata

        from firmware_protocol import cores

        try:
            version = metadata.version("uarm-rig")
        except metadata.PackageNotFoundError:
            version = "not installed"
        lines = [f"{cores.COMPONENTS[name].label}: {line}" for name, line in cores.report().items()]
        print("\n".join([f"rig {version}", *lines]))
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole parser; with `only`, the one command's arguments alone (the others by name and help), so a
    command imports its own module and no other's (`rig --help` none)."""
    from .args import OneLineParser

    parser = OneLineParser(
        prog="rig", description="UARM rig driver: the paper's experiment on the real or the simulated rig."
    )
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the version and which cores run (compiled or the Python reference)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only is None or name == only:
            mod = importlib.import_module(f"rig.cli.{module}")
            mod.add_arguments(p)
            p.set_defaults(_run=mod.run)
    return parser


def _command(argv: Sequence[str]) -> str | None:
    """The command named on the line: the first word that is not an option (rig's own take no value)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    from firmware_protocol.errors import ProtocolError
    from rig.errors import RigError, Terminated

    from .args import one_line_stderr

    one_line_stderr()
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_command(argv) or "")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a bad argument (one line already printed, code 2) or --help (0)
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    try:
        return int(args._run(args) or 0)
    except (RigError, ProtocolError) as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return 130
    except Terminated as exc:  # before a run folder existed (after, the run reports it in stop.json)
        print(f"rig {args.command}: {exc}", file=sys.stderr)
        return 143  # 128 + SIGTERM, as a shell reports it


def entry() -> None:
    """The console script: main(), then late signals ignored while the interpreter exits. A storm of
    SIGINT that outlasts a run (the drives safe, its files written, the signal policy gone) would
    otherwise print a KeyboardInterrupt traceback from the interpreter's shutdown."""
    import signal

    code = main()
    for sig in (signal.SIGINT, signal.SIGPIPE):
        signal.signal(sig, signal.SIG_IGN)
    sys.exit(code)


if __name__ == "__main__":
    entry()

"""rig run: the Section 7 experiment under one controller."""

from __future__ import annotations

import argparse
import os
import sys

from rig.names import CONTROLLERS, FAULT_KINDS

from . import args as types


def add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=types.path, help="rig config YAML (default configs/uarm.yaml)")
    p.add_argument("--backend", choices=("sim", "rig"), default="sim",
                   help="sim: the simulated rig in this process (python-can interface uarm-sim), lockstep; "
                        "rig: the configured bus")
    p.add_argument("--out", type=types.path, default="runs", help="folder for run folders (default runs/)")
    p.add_argument("--seed", type=types.seed,
                   help="seed of the simulated rig's noise (default: the config's)")
    p.add_argument("--duration", type=types.duration,
                   help="seconds to run, at most 86400 (default: the trajectory's T)")
    p.add_argument("--plot", action="store_true",
                   help="draw Figures 9-12 into the run folder (compare: Figs. 10-12 with the five overlaid)")
    add_figure_options(p)


def add_figure_options(p: argparse.ArgumentParser) -> None:
    """--format and --dpi of the figures (rig plot, and --plot of rig run and rig compare)."""
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png", dest="fig_format",
                   help="figure file format (default png; pdf and svg are vector, for a paper)")
    p.add_argument("--dpi", type=types.positive_float, default=200.0,  # rig.experiment.plots.DEFAULT_DPI
                   help="resolution of a PNG figure in dots per inch (default 200: 1280x800 px)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=CONTROLLERS, help="default: the config's (fs1)")
    add_common(p)
    p.add_argument("--fault", type=types.fault, action="append", default=[], metavar="KIND[:KEY=VALUE,...]",
                   help="inject a fault into the simulated rig (repeatable), e.g. "
                        "silent:node=joint2,after=1.0; kinds: " + ", ".join(FAULT_KINDS))
    p.add_argument("--outputs", type=types.outputs, metavar="LIST",
                   help="what to write beside the record samples.bin: a comma-separated list of csv "
                        "(samples.csv), mat (samples.mat), trace (bus.log, catalogue.dbc), figures "
                        "(as --plot), or none (default: the config's run.outputs, csv,mat,trace); "
                        "rig export makes the CSV and .mat later")
    p.add_argument("--no-approach", action="store_true",
                   help="refuse to start when the arm is not at the trajectory's start, instead of moving it "
                        "there first (approach.enabled: false)")
    p.add_argument("--pace", action="store_true",
                   help="sim backend: hold the lockstep run to the wall clock (the same numbers, at the real "
                        "rig's speed), to watch it live in rig monitor or Foxglove")
    p.add_argument("--realtime", type=types.realtime_priority, metavar="PRIO",
                   help="run SCHED_FIFO at this priority (1-99), as `chrt -f PRIO` would: what keeps a 1 kHz "
                        "loop on time on a busy machine, with its memory locked; needs root, CAP_SYS_NICE "
                        "and CAP_IPC_LOCK, or rtprio and memlock limits (rig doctor checks them)")
    p.add_argument("--cpu", type=types.cpu, metavar="N",
                   help="run on CPU N only (best an isolated one: isolcpus=N), as `taskset -c N` would")
    p.add_argument("--foxglove", nargs="?", const="127.0.0.1:8765", metavar="HOST:PORT",
                   help="serve the run live to Foxglove over WebSocket (default 127.0.0.1:8765; another "
                        "interface only when named), the simulated rig paced to real time (--pace); needs "
                        "the monitor extra")
    p.epilog = ("Emergency stop while running: kill -USR1 <pid>, or type e and Enter in this terminal. "
                "A tripped check, Ctrl-C or SIGTERM stop the rig (zero torque, brakes, drives disabled), "
                "print one line naming the check, value, limit, cycle and time, and exit 1.")


def _out(line: str) -> None:
    """A line on stdout; a reader that went away (`rig run | head -1`) is no failure of the run: stdout
    points at /dev/null from then on, so neither this nor the interpreter's last flush raises."""
    try:
        print(line, flush=True)
    except BrokenPipeError:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)


def run(args: argparse.Namespace) -> int:
    from rig.safety.signals import run_signals

    # the run's signal policy from the start, so threads made before the run (the Foxglove server's)
    # inherit its mask, and until the last line is printed
    with run_signals() as signals:
        code = _run(args)
    if signals.received:
        print(f"rig run: signals received: {signals.late()}", file=sys.stderr)
    return code


def _run(args: argparse.Namespace) -> int:
    from rig.config import ConfigError
    from rig.experiment.progress import ProgressBar
    from rig.experiment.runner import run_experiment
    from rig.experiment.table4 import format_table, is_paper_task
    from rig.loading import load_config, with_faults

    cfg = load_config(args.config)
    if args.outputs is not None:  # the config's run.outputs, replaced for this run (meta.yaml records it)
        cfg = cfg.model_copy(update={"run": cfg.run.model_copy(update={"outputs": args.outputs})})
    from rig.realtime import RealtimeRecord, RealtimeRequest, enter_realtime, granted

    # what the loop runs under goes into meta.yaml either way (a `chrt -f` from outside shows there too)
    realtime = granted(RealtimeRecord(None, None, False))
    if args.realtime is not None or args.cpu is not None:
        # every right checked here, before a bus is opened; the memory is locked before activation
        realtime = enter_realtime(RealtimeRequest(args.realtime, args.cpu))
        print(realtime.line(), file=sys.stderr)
    if args.fault:
        if args.backend != "sim":
            raise ConfigError("--fault: faults are injected into the simulated rig only (--backend sim)")
        cfg = with_faults(cfg, args.fault)  # run_experiment refuses YAML faults on the real rig too
    if args.no_approach:
        cfg = cfg.model_copy(update={"approach": cfg.approach.model_copy(update={"enabled": False})})
    name = args.controller or cfg.control.controller
    bar = ProgressBar(name)
    extra = {}
    publisher = None
    pace = args.pace
    if args.foxglove is not None:
        from rig.experiment.row import columns
        from rig.export.scene import ArmGeometry
        from rig.export.urdf import urdf_xml
        from rig.monitor.foxglove import FoxglovePublisher, parse_address

        host, port = parse_address(args.foxglove)
        publisher = FoxglovePublisher(host, port, columns(cfg.n_joints),
                                      joint_names=[j.name for j in cfg.joints],
                                      geometry=ArmGeometry.from_config(cfg), urdf=urdf_xml(cfg),
                                      simulated=args.backend == "sim", rate_hz=cfg.timing.rate_hz, hold=True)
        print(f"foxglove: ws://{publisher.host}:{publisher.port}", file=sys.stderr)
        extra["publishers"] = [publisher]  # the loop calls on_row each cycle; finish() below closes it
        # Lockstep would finish the 4 s run in a fraction of a second, before a viewer saw anything:
        # watched live, the simulated rig runs at the real rig's speed (the same numbers, --pace).
        pace = pace or args.backend == "sim"
    result = None
    try:
        result = run_experiment(cfg, controller=name, backend=args.backend, out=args.out, seed=args.seed,
                                duration=args.duration, progress=bar, pace=pace, realtime=realtime, **extra)
    finally:
        if publisher is not None:
            publisher.finish(result.stop if result is not None else None)
    if publisher is not None and publisher.failed_handshakes:
        print(f"foxglove: {publisher.failed_handshakes} connection(s) dropped: not a Foxglove WebSocket "
              "client (failed handshake)", file=sys.stderr)
    if not result.stop.ok:
        bar.finish()  # the bar stopped short of its end: close its line
    _out(f"run folder: {result.folder}")
    if "L2_rad" in result.metrics or not result.stop.ok:  # a completed run that never controlled has none
        # the paper's own scenario; the default config's task is the paper's (no second read of it)
        paper = (args.config is None or is_paper_task(cfg)) and args.duration is None and not cfg.faults
        stopped = {} if result.stop.ok else {result.controller: result.stop}
        _out(format_table({result.controller: result.metrics}, paper=paper, stopped=stopped))
    if args.plot or "figures" in cfg.run.outputs:
        from rig.experiment.plots import plot_run

        for path in plot_run(result.folder, args.fig_format, args.dpi):
            _out(f"figure: {path}")
    if not result.stop.ok:
        from rig.experiment.stopped import line

        print(f"rig run: stopped: {line(result.stop)}", file=sys.stderr)
        return 1
    return 0

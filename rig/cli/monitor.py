"""rig monitor: a live dashboard beside a run (its folder as it grows), or of the bus (listen-only)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR",
                   help="the run folder to watch (default: the newest under --runs)")
    p.add_argument("--runs", default="runs", help="where to look for the newest run (default runs/)")
    p.add_argument("--window", type=float, default=5.0, help="seconds of history in the plots (default 5)")
    p.add_argument("--bus", action="store_true",
                   help="listen to the configured CAN bus instead (nothing is sent), decoded with the "
                        "catalogue")
    p.add_argument("--config", help="rig config YAML for --bus (default configs/uarm.yaml)")
    p.add_argument("--interface", help="python-can interface for --bus (default: the config's bus.can)")
    p.add_argument("--channel", help="python-can channel for --bus (default: the config's bus.can)")
    p.epilog = ("Keys: e sends the operator e-stop to the run (SIGUSR1 to the pid in its meta.yaml), "
                "q quits. The monitor only reads the run folder; the run does not know it is watched.")


def run(args: argparse.Namespace) -> int:
    from rig.errors import RigError

    try:
        from rig.monitor.app import BusMonitorApp, MonitorApp
    except ImportError as exc:
        raise RigError(f"rig monitor needs the monitor extra (pip install -e '.[monitor]'): {exc}") from None
    if not args.window > 0:
        raise RigError(f"--window must be a positive number of seconds, got {args.window}")
    if args.bus:
        if args.run_dir:
            raise RigError("--bus listens to the bus; it takes no RUN_DIR")
        from rig.loading import load_config
        from rig.monitor.busstats import BusStats
        from rig.monitor.listen import open_listen_only

        cfg = load_config(args.config)
        bus, name = open_listen_only(cfg.bus.can, interface=args.interface, channel=args.channel)
        try:
            kinds = {j.node_id: "JOINT" for j in cfg.joints} | {cfg.sensor.node_id: "DAQ"}
            stats = BusStats(bitrate=cfg.bus.can.bitrate, kinds=kinds)
            BusMonitorApp(bus, stats, f"listening on {name}").run()
        finally:
            bus.shutdown()
        return 0
    if args.interface or args.channel:
        raise RigError("--interface and --channel go with --bus")
    from rig.monitor.source import RunSource, newest_run

    MonitorApp(RunSource(args.run_dir or newest_run(args.runs), window_s=args.window)).run()
    return 0

"""Opening the configured CAN bus to listen only: nothing is ever sent from it.

python-can has no portable listen-only switch; where the interface has a passive state (pcan, some
others) it is set, and everywhere the monitor simply never calls send().
"""

from __future__ import annotations

import can

from rig.config.bus import CanBusConfig
from rig.errors import RigError


def open_listen_only(cfg: CanBusConfig, *, interface: str | None = None,
                     channel: str | None = None) -> tuple[can.BusABC, str]:
    """(bus, "interface:channel") from the config's bus.can section, with command-line overrides."""
    iface = interface or cfg.interface
    chan = channel or cfg.channel
    kwargs: dict[str, object] = {"interface": iface, "channel": chan, "bitrate": cfg.bitrate}
    if cfg.fd:
        kwargs["fd"] = True
    kwargs.update(cfg.options)
    try:
        bus = can.Bus(**kwargs)
    except Exception as exc:  # python-can raises CanError, OSError, ValueError, ImportError... by interface
        raise RigError(f"cannot open CAN bus (interface {iface!r}, channel {chan!r}) to listen: "
                       f"{type(exc).__name__}: {exc}") from None
    try:
        bus.state = can.BusState.PASSIVE
    except (NotImplementedError, can.CanError, AttributeError, ValueError):
        pass  # no passive mode on this interface: listening is still all the monitor does
    return bus, f"{iface}:{chan}"

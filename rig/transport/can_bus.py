"""A transport over any python-can bus: socketcan, pcan, kvaser, slcan, socketcand, virtual, ...

The bus is opened from the config with every option passed through unchanged, so whatever python-can
supports works without code here. Error frames, remote frames and 29-bit frames are not the catalogue's:
they are counted, shown to the tap, and never returned.
"""

from __future__ import annotations

import time

import can

from rig.config.bus import CanBusConfig
from rig.errors import BusLost, RigError

from .base import Frame, Transport
from .message import makers


def _interface(name: str) -> str:
    """The python-can interface to open for a configured one: `slcan` is our `uarm-slcan` (one read of
    what is waiting, rig/transport/slcan.py) while the installed python-can reads a byte a call."""
    if name == "slcan" and _stock_slcan_reads_bytewise():
        return "uarm-slcan"
    return name


def _stock_slcan_reads_bytewise() -> bool:
    parts = can.__version__.split(".")[:3]
    try:
        return tuple(int(p) for p in parts) <= (4, 6, 1)
    except ValueError:  # a development build: assume it has the fix
        return False


class CanTransport(Transport):
    def __init__(self, bus: can.BusABC, *, name: str, fd: bool = False, send_timeout: float = 0.1) -> None:
        super().__init__()
        self._bus = bus
        self._bus_send, self._bus_recv = bus.send, bus.recv  # bound once, not on every frame
        made = makers()
        self._message, self._accept = made.frame, made.accept
        self.name = name
        self._fd = fd
        self._send_timeout = send_timeout
        self._counts.update(error_frames=0, ignored_frames=0)

    @classmethod
    def open(cls, cfg: CanBusConfig) -> CanTransport:
        """Open the configured bus; a failure names the interface, the channel and python-can's reason."""
        kwargs: dict[str, object] = {
            "interface": _interface(cfg.interface),
            "channel": cfg.channel,
            "bitrate": cfg.bitrate,
        }
        if cfg.fd:
            kwargs["fd"] = True
        kwargs.update(cfg.options)
        try:
            bus = can.Bus(**kwargs)
        except (
            Exception
        ) as exc:  # python-can raises CanError, OSError, ValueError, ImportError... by interface
            raise RigError(
                f"cannot open CAN bus (interface {cfg.interface!r}, channel {cfg.channel!r}): "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        return cls(bus, name=f"{cfg.interface}:{cfg.channel}", fd=cfg.fd)

    def send(self, frame_id: int, data: bytes) -> None:
        msg = self._message(frame_id, data, time.time(), self.name, False, self._fd)
        try:
            self._bus_send(msg, self._send_timeout)
        except (can.CanError, OSError) as exc:
            raise BusLost(f"{self.name}: sending frame 0x{frame_id:03X} failed: {exc}") from exc
        self._counts["sent"] += 1
        tap = self.tap
        if tap is not None:
            tap(msg)

    def recv(self, timeout: float) -> Frame | None:
        """The next data frame with an 11-bit id; the rest are counted (and tapped) on the way.

        Written for the lockstep case, a data frame already waiting: the bus is asked first without
        waiting, and the clock is read (for the deadline) only when that gives nothing or something
        else; a real bus, where the frame is still on its way, pays one extra non-blocking poll."""
        bus_recv, accept, wait, end = self._bus_recv, self._accept, 0.0, None
        while True:
            try:
                msg = bus_recv(wait)
            except (can.CanError, OSError) as exc:
                raise BusLost(f"{self.name}: receiving failed: {exc}") from exc
            if msg is not None:
                frame = accept(msg)  # marked received; None for an error, remote or 29-bit frame
                tap = self.tap
                if tap is not None:
                    tap(msg)
                if frame is not None:
                    self._counts["received"] += 1
                    return frame
                self._counts["error_frames" if msg.is_error_frame else "ignored_frames"] += 1
            if end is None:
                end = time.monotonic() + timeout
            wait = end - time.monotonic()
            if wait <= 0.0:
                return None

    def _close(self) -> None:
        self._bus.shutdown()

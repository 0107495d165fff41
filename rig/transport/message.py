"""A can.Message that is cheap to make and to copy.

Every frame of a lockstep cycle (seven of them) becomes a can.Message on the host's side, because the
host speaks python-can's API to every bus, the simulated one included. can.Message's keyword
constructor matches keywords and checks, and its __deepcopy__ goes through copy.deepcopy; setting the
slots directly from a plain function with positional arguments skips both, and rig._chal's Maker
(rig/csrc/hal.c) makes the same message slot by slot in C (`makers()` chooses, through
firmware_protocol.cores' component "hal"; docs/performance.md has the figures). Fields and behaviour
are exactly can.Message's (data a bytearray of its own, dlc its length), so any python-can tool reads it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import can

from firmware_protocol import cores

from .base import Frame

_new = object.__new__


def frame(frame_id: int, data: bytes, timestamp: float = 0.0, channel: Any = None, is_rx: bool = True,
          is_fd: bool = False) -> CheapCopyMessage:
    """A data frame with an 11-bit id, as can.Message(..., is_extended_id=False, check=False).

    Positional arguments on the hot paths: keyword matching alone is a measurable part of a call."""
    m = _new(CheapCopyMessage)
    m.timestamp = timestamp
    m.arbitration_id = frame_id
    m.is_extended_id = False
    m.is_remote_frame = False
    m.is_error_frame = False
    m.channel = channel
    m.data = payload = bytearray(data)
    m.dlc = len(payload)
    m.is_fd = is_fd
    m.is_rx = is_rx
    m.bitrate_switch = False
    m.error_state_indicator = False
    return m


def copy_message(msg: can.Message, timestamp: float, channel: Any, is_rx: bool) -> CheapCopyMessage:
    """An independent copy of any can.Message (its own data), restamped as a receiver sees it."""
    m = _new(CheapCopyMessage)
    m.timestamp = timestamp
    m.arbitration_id = msg.arbitration_id
    m.is_extended_id = msg.is_extended_id
    m.is_remote_frame = msg.is_remote_frame
    m.is_error_frame = msg.is_error_frame
    m.channel = channel
    m.data = bytearray(msg.data)
    m.dlc = msg.dlc
    m.is_fd = msg.is_fd
    m.is_rx = is_rx
    m.bitrate_switch = msg.bitrate_switch
    m.error_state_indicator = msg.error_state_indicator
    return m


class CheapCopyMessage(can.Message):
    __slots__ = ()

    def __deepcopy__(self, memo: dict[int, Any] | None) -> CheapCopyMessage:
        return copy_message(self, self.timestamp, self.channel, self.is_rx)


Burst = Callable[[Sequence[tuple[int, bytes]], float, Any], list]
_frame = tuple.__new__  # _frame(Frame, (id, data, t)): the NamedTuple without its keyword-capable __new__


class Makers(NamedTuple):
    frame: Callable[..., CheapCopyMessage]
    burst: Burst
    accept: Callable[[can.Message], Frame | None]


def accept(msg: can.Message) -> Frame | None:
    """What the host takes of a received message: marked received (is_rx), and the Frame of a data frame
    with an 11-bit id; None for an error frame, a remote frame or a 29-bit id (the catalogue has none)."""
    msg.is_rx = True
    if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
        return None
    return _frame(Frame, (msg.arbitration_id, bytes(msg.data), msg.timestamp))


def burst(frames: Sequence[tuple[int, bytes]], timestamp: float, channel: Any) -> list[CheapCopyMessage]:
    """The received messages of several frames stamped alike (a node's answers to one SYNC)."""
    return [frame(frame_id, data, timestamp, channel) for frame_id, data in frames]


PYTHON = Makers(frame, burst, accept)


def makers(core: str = "auto") -> Makers:
    """frame, burst and accept for `core`: rig._chal's Maker when it is built and chosen, else the
    functions above."""
    mod = cores.choose("hal", core)
    if mod is None:
        return PYTHON
    try:
        maker = mod.Maker(CheapCopyMessage, Frame, accept)
    except TypeError:  # a python-can whose Message fields are not plain __slots__: the reference runs
        if core == "compiled":
            raise
        return PYTHON
    return Makers(maker.one, maker.burst, maker.accept)

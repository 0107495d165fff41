"""A can.Message that is cheap to make and to copy.

python-can's `virtual` bus deep-copies every frame for every receiver; can.Message's own __deepcopy__
goes through copy.deepcopy of its bytearray (~13 µs here), its keyword constructor ~1.5 µs. Both are
done here by setting the slots directly (~0.8 µs): seven frames a cycle, in a lockstep simulation whose
cycle is otherwise a few hundred µs. Fields and behaviour are exactly can.Message's (data a bytearray of
its own, dlc its length).
"""

from __future__ import annotations

from typing import Any

import can

_new = object.__new__


class CheapCopyMessage(can.Message):
    __slots__ = ()

    @classmethod
    def frame(
        cls, frame_id: int, data: bytes, *, timestamp: float = 0.0, channel: Any = None,
        is_rx: bool = True, is_fd: bool = False,
    ) -> CheapCopyMessage:
        """A data frame with an 11-bit id, as can.Message(..., is_extended_id=False, check=False)."""
        m = _new(cls)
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

    def __deepcopy__(self, memo: dict[int, Any] | None) -> CheapCopyMessage:
        m = _new(CheapCopyMessage)
        m.timestamp = self.timestamp
        m.arbitration_id = self.arbitration_id
        m.is_extended_id = self.is_extended_id
        m.is_remote_frame = self.is_remote_frame
        m.is_error_frame = self.is_error_frame
        m.channel = self.channel
        m.data = bytearray(self.data)
        m.dlc = self.dlc
        m.is_fd = self.is_fd
        m.is_rx = self.is_rx
        m.bitrate_switch = self.bitrate_switch
        m.error_state_indicator = self.error_state_indicator
        return m

"""A can.Message whose copy is cheap.

python-can's `virtual` bus deep-copies every frame for every receiver; can.Message's own __deepcopy__
goes through copy.deepcopy of its bytearray (~13 µs here), a fresh Message from the same fields ~3 µs.
Seven frames a cycle make that the difference for a lockstep simulation. Fields and behaviour are
exactly can.Message's.
"""

from __future__ import annotations

from typing import Any

import can


class CheapCopyMessage(can.Message):
    __slots__ = ()

    def __deepcopy__(self, memo: dict[int, Any] | None) -> CheapCopyMessage:
        return CheapCopyMessage(
            timestamp=self.timestamp,
            arbitration_id=self.arbitration_id,
            is_extended_id=self.is_extended_id,
            is_remote_frame=self.is_remote_frame,
            is_error_frame=self.is_error_frame,
            channel=self.channel,
            dlc=self.dlc,
            data=self.data,  # Message() copies it into a new bytearray
            is_fd=self.is_fd,
            is_rx=self.is_rx,
            bitrate_switch=self.bitrate_switch,
            error_state_indicator=self.error_state_indicator,
            check=False,
        )

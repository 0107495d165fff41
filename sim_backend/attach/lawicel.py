"""The adapter side of the SLCAN (LAWICEL) ASCII protocol, pure: bytes in, replies and frames out.

A LAWICEL adapter reads commands terminated by CR and answers each with CR (done) or BEL (refused). It
forwards bus frames to the host only while the channel is open (after `O`), which is also what keeps a
pty from filling with heartbeats before anyone listens.
"""

from __future__ import annotations

from dataclasses import dataclass, field

OK = b"\r"
ERROR = b"\a"
MAX_LINE = 64  # the longest valid command ("T" + 8 id + 1 dlc + 16 data + 4 timestamp) is 30 characters
VERSION = b"V1013\r"
SERIAL_NUMBER = b"NSIM1\r"
_HEX = frozenset(b"0123456789abcdefABCDEF")


@dataclass(frozen=True)
class HostFrame:
    """A frame the host asked the adapter to put on the bus."""

    arbitration_id: int
    data: bytes
    is_extended_id: bool = False
    is_remote_frame: bool = False


@dataclass
class LawicelAdapter:
    """State of one adapter: open or closed, bitrate code, timestamps on/off, error counts."""

    is_open: bool = False
    bitrate_code: int | None = None
    timestamps: bool = False
    refused: int = 0  # commands answered with BEL
    overlong: int = 0  # lines longer than MAX_LINE, refused
    _line: bytearray = field(default_factory=bytearray)

    def feed(self, chunk: bytes) -> tuple[bytes, list[HostFrame]]:
        """Consume bytes from the host; return the reply bytes and the frames to put on the bus."""
        replies = bytearray()
        frames: list[HostFrame] = []
        for byte in chunk:
            if byte == 0x0D:
                line = bytes(self._line)
                self._line.clear()
                reply, frame = self._command(line)
                replies += reply
                if frame is not None:
                    frames.append(frame)
            elif byte == 0x0A:
                continue  # some hosts send CR LF; LF alone is not a terminator
            elif len(self._line) <= MAX_LINE:
                self._line.append(byte)  # one byte past MAX_LINE marks the line overlong; no more is kept
        return bytes(replies), frames

    def format_frame(self, arbitration_id: int, data: bytes, now_s: float = 0.0) -> bytes | None:
        """A bus frame as the adapter sends it to the host, or None while the channel is closed."""
        if not self.is_open:
            return None
        if arbitration_id > 0x7FF:
            text = f"T{arbitration_id:08X}{len(data):d}{data.hex().upper()}"
        else:
            text = f"t{arbitration_id:03X}{len(data):d}{data.hex().upper()}"
        if self.timestamps:
            text += f"{int(now_s * 1000.0) % 60000:04X}"
        return text.encode("ascii") + OK

    def _refuse(self) -> tuple[bytes, None]:
        self.refused += 1
        return ERROR, None

    def _command(self, line: bytes) -> tuple[bytes, HostFrame | None]:
        if len(line) > MAX_LINE:
            self.overlong += 1
            return self._refuse()
        if not line:
            return OK, None  # python-can writes an empty line for "no data bitrate"
        cmd, arg = chr(line[0]), line[1:]
        if cmd in "tTrR":
            return self._frame(cmd, arg)
        if cmd == "O" or cmd == "L":
            if self.is_open or arg:
                return self._refuse()
            self.is_open = True
            return OK, None
        if cmd == "C":
            if arg:
                return self._refuse()
            self.is_open = False  # closing a closed channel is harmless; python-can does it before S
            return OK, None
        if cmd == "S":
            if self.is_open or len(arg) != 1 or not (0x30 <= arg[0] <= 0x39):
                return self._refuse()
            self.bitrate_code = arg[0] - 0x30
            return OK, None
        if cmd in "sY":
            return (OK, None) if not self.is_open else self._refuse()
        if cmd == "V":
            return VERSION, None
        if cmd == "N":
            return SERIAL_NUMBER, None
        if cmd == "F":
            return b"F00\r", None  # no error flags: a simulated bus never overruns
        if cmd == "Z":
            if arg not in (b"0", b"1"):
                return self._refuse()
            self.timestamps = arg == b"1"
            return OK, None
        if cmd in "MmXWQ":
            return OK, None  # acceptance filters and the like: accepted, nothing filtered
        return self._refuse()

    def _frame(self, cmd: str, arg: bytes) -> tuple[bytes, HostFrame | None]:
        if not self.is_open:
            return self._refuse()
        extended = cmd in "TR"
        id_len = 8 if extended else 3
        if len(arg) < id_len + 1 or not all(b in _HEX for b in arg[:id_len]):
            return self._refuse()
        arbitration_id = int(arg[:id_len], 16)
        dlc_char = arg[id_len]
        if not 0x30 <= dlc_char <= 0x38:
            return self._refuse()
        dlc = dlc_char - 0x30
        payload = arg[id_len + 1 :]
        if arbitration_id > (0x1FFFFFFF if extended else 0x7FF):
            return self._refuse()
        if cmd in "rR":
            if payload:
                return self._refuse()
            return (b"z\r" if cmd == "r" else b"Z\r"), HostFrame(arbitration_id, b"", extended, True)
        if len(payload) != 2 * dlc or not all(b in _HEX for b in payload):
            return self._refuse()
        frame = HostFrame(arbitration_id, bytes.fromhex(payload.decode("ascii")), extended, False)
        return (b"z\r" if cmd == "t" else b"Z\r"), frame

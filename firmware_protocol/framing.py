"""CAN frames over a serial line: the same (frame id, payload) pairs, COBS-delimited, CRC-16 checked.

On the wire, one frame is

    0x00 | COBS( id_hi id_lo | payload (0..max_payload bytes) | crc_hi crc_lo ) | 0x00

- id: the 11-bit CAN frame id, big-endian in two bytes; the top 5 bits are reserved and must be 0.
- crc: CRC-16/CCITT-FALSE (see crc.py) over the id bytes and the payload, big-endian.
- A delimiter both before and after: garbage on an idle line (noise, a node's boot messages) is cut
  off by the frame's leading 0x00, so a good frame after garbage is never lost. `encode_frames`
  shares one delimiter between consecutive frames.
The payload length is the packet length minus 4, so no length byte is needed, and the decoder
bounds it (8 for classic CAN, up to 64 for CAN FD).

This Python is the reference. When the C framing (csrc/framing.c, the extension _cframing) is built and
UARM_PURE_PYTHON is not set, `encode_frame`, `encode_frames` and `FrameDecoder.feed` run it for what is
good (see framing_core) and this code for anything else: every error and counter rule is written once.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from . import cobs, framing_core
from .catalogue import CATALOGUE
from .crc import crc16
from .errors import CrcError, FramingError, ProtocolError, frame_label

DELIMITER = b"\x00"
HEADER_BYTES = 2
CRC_BYTES = 2
MAX_ID = 0x7FF
CLASSIC_MAX_PAYLOAD = 8
FD_MAX_PAYLOAD = 64


def _label(frame_id: int) -> str:
    """'ENC_STATE node 2 (0x182)' when the catalogue knows the id, else just the id."""
    try:
        spec, node = CATALOGUE.lookup(frame_id)
    except ProtocolError:
        return f"id 0x{frame_id:03X}"
    return frame_label(spec.name, frame_id, node if spec.node_addressed else None)


def _packet(frame_id: int, payload: bytes, max_payload: int) -> bytes:
    if not isinstance(frame_id, int) or not 0 <= frame_id <= MAX_ID:
        raise FramingError(f"serial frame: id {frame_id!r} is not an 11-bit CAN id")
    if len(payload) > max_payload:
        size = len(payload)
        raise FramingError(f"serial frame {_label(frame_id)}: payload of {size} bytes, over {max_payload}")
    body = bytes((frame_id >> 8, frame_id & 0xFF)) + bytes(payload)
    crc = crc16(body)
    return cobs.encode(body + bytes((crc >> 8, crc & 0xFF)))


def encode_frame(frame_id: int, payload: bytes, max_payload: int = CLASSIC_MAX_PAYLOAD) -> bytes:
    """One frame with its leading and trailing delimiter."""
    c = framing_core.module()
    if c is not None:
        wire = c.encode_frame(frame_id, payload, max_payload)
        if wire is not None:  # else not a frame the C takes (a bad id or length): the Python says why
            return wire
    return DELIMITER + _packet(frame_id, payload, max_payload) + DELIMITER


def encode_frames(frames: Iterable[tuple[int, bytes]], max_payload: int = CLASSIC_MAX_PAYLOAD) -> bytes:
    """Several frames in one write, one delimiter between each and at both ends."""
    c = framing_core.module()
    if c is not None:
        if type(frames) is not list and type(frames) is not tuple:
            frames = list(frames)  # the C reads a list; the Python below must see the same frames
        wire = c.encode_frames(frames, max_payload)
        if wire is not None:  # else a frame the C does not take (a bad id or length): the Python says why
            return wire
    packets = [_packet(fid, payload, max_payload) for fid, payload in frames]
    return DELIMITER + DELIMITER.join(packets) + DELIMITER if packets else b""


def max_packet_bytes(max_payload: int) -> int:
    """Longest COBS packet (delimiters excluded) a frame with `max_payload` bytes can become."""
    raw = HEADER_BYTES + max_payload + CRC_BYTES
    return raw + raw // 254 + 1


def decode_packet(packet: bytes, max_payload: int = CLASSIC_MAX_PAYLOAD) -> tuple[int, bytes]:
    """(frame id, payload) of one packet (delimiters removed). FramingError or CrcError if it is bad."""
    if len(packet) > max_packet_bytes(max_payload):
        raise FramingError(f"serial frame: packet of {len(packet)} bytes, longer than any valid frame")
    body = cobs.decode(packet)
    n = len(body)
    if n < HEADER_BYTES + CRC_BYTES:
        raise FramingError(f"serial frame: {n} bytes after COBS, fewer than id + CRC (truncated)")
    frame_id = body[0] << 8 | body[1]
    if n - HEADER_BYTES - CRC_BYTES > max_payload:
        raise FramingError(f"serial frame claiming {_label(frame_id)}: payload over {max_payload} bytes")
    got, want = body[-2] << 8 | body[-1], crc16(body[:-2])
    if got != want:
        label = _label(frame_id)
        raise CrcError(f"serial frame claiming {label}: field crc: 0x{got:04X}, computed 0x{want:04X}")
    if frame_id > MAX_ID:
        raise FramingError(f"serial frame: field id: 0x{frame_id:04X} has reserved bits set")
    return frame_id, body[HEADER_BYTES:-CRC_BYTES]


@dataclass
class FramingStats:
    frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    bytes_discarded: int = 0


class FrameDecoder:
    """Turns an arbitrary byte stream, fed in pieces of any size, into (frame id, payload) pairs.

    A bad packet (CRC, COBS, length) is dropped and counted, never raised: the stream goes on and the
    next delimiter resynchronises. `last_error` keeps the latest reason for the log.
    `core` ("auto", "compiled", "python") picks who decodes the good packets (framing_core), once, here.
    """

    def __init__(self, max_payload: int = CLASSIC_MAX_PAYLOAD, core: str = "auto") -> None:
        if not 0 <= max_payload <= FD_MAX_PAYLOAD:
            raise FramingError(f"max_payload {max_payload} outside [0, {FD_MAX_PAYLOAD}]")
        self.max_payload = max_payload
        self._limit = max_packet_bytes(max_payload)
        self._buf = bytearray()
        self._overflow = False  # inside an over-long run: drop everything up to the next delimiter
        self.stats = FramingStats()
        self.last_error: ProtocolError | None = None
        self._c = framing_core.module(core)

    @property
    def core(self) -> str:
        """'compiled' or 'python': who decodes this decoder's good packets."""
        return "python" if self._c is None else "compiled"

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        """The frames that `data` completes, in order; a packet cut by its end waits for the next feed."""
        if self._c is not None:  # the C mirrors _feed, and calls _append/_end_packet/_decode for the rest
            return self._c.feed(self, data)
        return self._feed(data)

    def _feed(self, data: bytes) -> list[tuple[int, bytes]]:
        parts = bytes(data).split(DELIMITER)
        out: list[tuple[int, bytes]] = []
        self._append(parts[0])
        if len(parts) > 1:  # a delimiter ended the packet in the buffer
            self._end_packet(out)
            # Each part between two delimiters is a whole packet (the buffer is empty now): decoded as it
            # is, without the buffer; what follows the last delimiter starts the next packet.
            for part in parts[1:-1]:
                if part:  # back-to-back delimiters: idle line or a frame's leading delimiter
                    self._decode(part, out)
            self._append(parts[-1])
        return out

    def _append(self, part: bytes) -> None:
        if self._overflow:
            self.stats.bytes_discarded += len(part)
            return
        self._buf += part
        if len(self._buf) > self._limit:
            self.stats.framing_errors += 1
            self.stats.bytes_discarded += len(self._buf)
            self.last_error = FramingError(f"serial stream: over {self._limit} bytes without a delimiter")
            self._buf.clear()
            self._overflow = True

    def _end_packet(self, out: list[tuple[int, bytes]]) -> None:
        packet = bytes(self._buf)
        self._buf.clear()
        if self._overflow:
            self._overflow = False
            return
        if packet:  # else back-to-back delimiters: idle line or a frame's leading delimiter
            self._decode(packet, out)

    def _decode(self, packet: bytes, out: list[tuple[int, bytes]]) -> None:
        try:
            out.append(decode_packet(packet, self.max_payload))
        except CrcError as exc:
            self.stats.crc_errors += 1
            self.stats.bytes_discarded += len(packet)
            self.last_error = exc
            return
        except FramingError as exc:  # an over-long packet too: decode_packet bounds the length
            self.stats.framing_errors += 1
            self.stats.bytes_discarded += len(packet)
            self.last_error = exc
            return
        self.stats.frames += 1

"""The simulated rig behind a socketcand-style server on 127.0.0.1 (python-can's `socketcand` interface).

socketcand's ASCII protocol: the server greets `< hi >`, the client sends `< open BUS >` and `< rawmode >`
(each answered `< ok >`), then frames flow as `< send ID DLC B0 .. >` (client) and
`< frame ID SECS.USECS DATA >` (server). python-can reads each handshake reply with one recv() and compares
it exactly, so a reply must never share a TCP segment with what follows: the server sends nothing else
until the client has spoken again or SETTLE_S has passed, and it sets TCP_NODELAY.
One client at a time; a second waits in the listen backlog until the first leaves.
The client's socket never blocks a send (a zero send timeout): a client that stops reading must not stall
the simulated rig, so what TCP does not take is kept up to a bound and then dropped, whole frames at a
time, and counted in `dropped_bytes` (as the pty attachments do).
"""

from __future__ import annotations

import select
import socket
import time
from typing import TYPE_CHECKING

from rig.config import RigConfig
from sim_backend.errors import SimError

from .base import Attachment
from .outbox import Outbox

if TYPE_CHECKING:
    from sim_backend.simrig import SimRig

_QUICKACK = getattr(socket, "TCP_QUICKACK", None)  # Linux; it lapses, so it is set after every recv
SETTLE_S = 0.05  # after the last handshake reply, before the first frame goes out
MAX_BUFFER = 4096  # characters of an unterminated command kept from the client


class SocketcandAttachment(Attachment):
    kind = "socketcand"

    def __init__(
        self, cfg: RigConfig, *, seed: int = 0, port: int = 0, bus_name: str | None = None,
        rig: SimRig | None = None,
    ) -> None:
        super().__init__(cfg, seed=seed, rig=rig)
        self.host = "127.0.0.1"  # loopback only: the simulated rig is never reachable from elsewhere
        self.port = port
        self.bus_name = bus_name if bus_name is not None else cfg.bus.can.channel
        self._server: socket.socket | None = None
        self._client: socket.socket | None = None
        self._buffer = ""
        self._raw = False
        self._quiet_until = 0.0
        self._out = Outbox(b">")
        self.bad_commands = 0

    @property
    def dropped_bytes(self) -> int:
        """Output dropped while a client held the connection without reading."""
        return self._out.dropped_bytes

    def _open(self) -> None:
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            server.bind((self.host, self.port))
        except OSError as exc:
            server.close()
            raise SimError(f"cannot listen on {self.host}:{self.port}: {exc.strerror}") from exc
        server.listen(1)
        self.port = server.getsockname()[1]
        self._server = server

    # --- connection handling --------------------------------------------------------------------
    def _accept(self) -> None:
        assert self._server is not None
        client, _ = self._server.accept()
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        client.setblocking(False)  # a send takes what fits now; select says when a recv has data
        self._client, self._buffer, self._raw = client, "", False
        self.host_connected()  # before the greeting: the new host meets a rig at power-up
        self._reply("< hi >")

    def _drop_client(self) -> None:
        if self._client is not None:
            self._client.close()
        self._client, self._buffer, self._raw = None, "", False
        self._out.clear()  # the next client starts with nothing of this one's

    def _send(self, text: str) -> None:
        """Queue `text` (whole `< .. >` records) and send what TCP takes now; never waits."""
        try:
            self._out.put(text.encode("ascii"), self._write)
        except OSError:  # the client is gone (reset, broken pipe)
            self._drop_client()

    def _write(self, data: bytearray) -> int:
        assert self._client is not None
        try:
            return self._client.send(data)
        except BlockingIOError:  # the client's window and our send buffer are full: keep it for later
            return 0

    def _reply(self, text: str) -> None:
        self._send(text)
        self._quiet_until = time.monotonic() + SETTLE_S

    def _receive(self, timeout: float) -> list[tuple[int, bytes, bool, bool]]:
        if self._client is not None and self._out.pending:  # what a slow client had no room for
            try:
                self._out.flush(self._write)
            except OSError:
                self._drop_client()
        watch = [self._client] if self._client is not None else [self._server]
        ready, _, _ = select.select(watch, [], [], timeout)
        if not ready:
            return []
        if self._client is None:
            self._accept()
            return []
        try:
            chunk = self._client.recv(4096)
            if _QUICKACK is not None:  # ack at once: a client without TCP_NODELAY waits for it (Nagle)
                self._client.setsockopt(socket.IPPROTO_TCP, _QUICKACK, 1)
        except BlockingIOError:  # select's readiness was spurious
            return []
        except ConnectionError:
            chunk = b""
        if not chunk:
            self._drop_client()
            return []
        self._quiet_until = 0.0  # the client spoke after our last reply: it has read that reply
        self._buffer += chunk.decode("ascii", errors="replace")
        return self._parse()

    def _parse(self) -> list[tuple[int, bytes, bool, bool]]:
        frames = []
        while True:
            start = self._buffer.find("<")
            end = self._buffer.find(">", start + 1) if start >= 0 else -1
            if end < 0:
                if start < 0 or len(self._buffer) > MAX_BUFFER:
                    self._buffer = ""
                break
            words = self._buffer[start + 1 : end].split()
            self._buffer = self._buffer[end + 1 :]
            frame = self._command(words)
            if frame is not None:
                frames.append(frame)
        return frames

    def _command(self, words: list[str]) -> tuple[int, bytes, bool, bool] | None:
        if words[:1] == ["open"] and len(words) == 2:
            if words[1] == self.bus_name:
                self._reply("< ok >")
            else:
                self._reply(f"< error bus {words[1]} is not served here, only {self.bus_name} >")
            return None
        if words == ["rawmode"]:
            self._raw = True
            self._reply("< ok >")
            return None
        if words[:1] == ["send"] and self._raw:
            frame = _parse_send(words[1:])
            if frame is not None:
                return frame
        self.bad_commands += 1
        return None

    def _transmit(self, frames: list[tuple[int, bytes]], now_s: float) -> None:
        if self._client is None or not self._raw or time.monotonic() < self._quiet_until:
            return  # like a bus with no listener: frames nobody receives are gone
        stamp = f"{time.time():.6f}"
        self._send("".join(f"< frame {fid:03X} {stamp} {data.hex().upper()} >" for fid, data in frames))

    def _close(self) -> None:
        self._drop_client()
        if self._server is not None:
            self._server.close()
            self._server = None

    def connection(self) -> dict[str, object]:
        return {
            "bus": {
                "kind": "can",
                "can": {
                    "interface": "socketcand",
                    "channel": self.bus_name,
                    "options": {"host": self.host, "port": self.port, "tcp_tune": True},
                },
            }
        }


def _parse_send(words: list[str]) -> tuple[int, bytes, bool, bool] | None:
    """`ID DLC B0 B1 ..` (hex, as python-can writes them) -> a frame, or None if malformed."""
    try:
        frame_id, dlc = int(words[0], 16), int(words[1], 16)
        data = bytes(int(b, 16) for b in words[2:])
    except (IndexError, ValueError):
        return None
    if dlc != len(data) or dlc > 8:
        return None
    return frame_id, data, len(words[0]) > 3, False

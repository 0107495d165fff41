"""A serial line carried over TCP on 127.0.0.1, as a serial-to-Ethernet gateway (ser2net and the like)
offers it: the host opens pyserial's `socket://127.0.0.1:PORT` URL, and the bytes are the same framed
protocol as on a device node. Same interface as `PtyEndpoint`, so the serial attachment runs on either.

Why it exists beside the pty: Linux hands every byte written to a pty (as to any tty) to the other side's
line discipline in a kernel worker thread of normal priority. On a machine whose cores are busy, that hop
waits for a core like any other thread, for milliseconds at times, even when host and simulator run with
real-time priority; loopback TCP delivers in the sender's own system call. One client at a time; a second
waits in the listen backlog until the first leaves. Writes never block: what TCP does not take now is
kept up to a bound and then dropped, whole records only (Outbox), as on the pty.
"""

from __future__ import annotations

import select
import socket

from sim_backend.errors import SimError

from .outbox import Outbox

_QUICKACK = getattr(socket, "TCP_QUICKACK", None)  # Linux; it lapses, so it is set again after every recv
HOST = "127.0.0.1"  # loopback only: the simulated rig is never reachable from elsewhere


class TcpLineEndpoint:
    def __init__(self, *, record_end: bytes, port: int = 0) -> None:
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            server.bind((HOST, port))
        except OSError as exc:
            server.close()
            raise SimError(f"cannot listen on {HOST}:{port}: {exc.strerror}") from exc
        server.listen(1)
        self._server = server
        self.port = server.getsockname()[1]
        self.path = f"socket://{HOST}:{self.port}"  # the pyserial URL a host opens
        self._client: socket.socket | None = None
        self._out = Outbox(record_end)
        self.unheard_bytes = 0  # output discarded while no host was connected
        self.hangups = 0  # hosts that left
        self._closed = False

    @property
    def dropped_bytes(self) -> int:
        """Output dropped while a host held the connection without reading."""
        return self._out.dropped_bytes

    @property
    def connected(self) -> bool:
        return self._client is not None

    present = connected  # known without a syscall, as the pty's

    def read(self, timeout: float) -> bytes:
        """Bytes from the host, waiting at most `timeout` s; b"" when none came. A waiting host is
        accepted here; one that closed is dropped here (a hangup)."""
        watch = self._client if self._client is not None else self._server
        if not select.select([watch], [], [], timeout)[0]:
            return b""
        if self._client is None:
            client, _ = self._server.accept()
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # a frame is a few bytes: now
            client.setblocking(False)
            self._client = client
            return b""
        try:
            data = self._client.recv(4096)
            if _QUICKACK is not None:  # ack at once: a host without TCP_NODELAY waits for it (Nagle)
                self._client.setsockopt(socket.IPPROTO_TCP, _QUICKACK, 1)
        except BlockingIOError:  # readiness was spurious
            return b""
        except ConnectionError:
            data = b""
        if not data:
            self._drop()
        return data

    def write(self, data: bytes) -> None:
        """Queue `data` (whole records) and send what TCP takes now; with no host, discard it."""
        if self._client is None:
            self.unheard_bytes += len(data)
            return
        try:
            self._out.put(data, self._send)
        except OSError:  # the host is gone (reset, broken pipe)
            self._drop()

    def flush(self) -> None:
        if self._client is not None and self._out.pending:
            try:
                self._out.flush(self._send)
            except OSError:
                self._drop()

    def _send(self, data: bytearray) -> int:
        assert self._client is not None
        try:
            return self._client.send(data)
        except BlockingIOError:  # the host's window and our send buffer are full: kept for later
            return 0

    def _drop(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
            self.hangups += 1
        self.unheard_bytes += self._out.clear()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._drop()
            self._server.close()

"""Byte links to a flight computer: TCP (server or client), UDP, serial; and a MAVLink stream over them.

Endpoints are written like MAVProxy's: `tcp:HOST:PORT`, `udp:HOST:PORT`, `serial:/dev/ttyACM0:921600`
(or just `/dev/ttyACM0:921600`). The simulator side *listens* (TCP accept, UDP bind and answer the
sender, serial open); the flight-computer side *connects*. Serial uses termios (no pyserial needed).
"""

import contextlib
import os
import select
import socket
import termios
import time
import tty
from dataclasses import dataclass
from typing import Any, Protocol

from sim_worker.hil.protocol import MAVLinkMessage
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.wire import Packed, Parser, frame

# How long an unpaced lockstep wait polls before it sleeps (`MavStream.poll`'s `spin_s`). In lockstep each side waits
# for the other every tick; a process asleep in select() takes tens to hundreds of µs to wake on a virtual machine's
# idle core, more than the tick's own work (docs/hil.md "Lockstep speed"). A millisecond covers a tick's answer; a
# longer gap (a run starting) falls back to sleeping. A paced run does not spin: there each side idles most of the
# period anyway, and spinning was measured to lengthen the round trip's tail.
LOCKSTEP_SPIN_S = 0.001


class LinkClosed(ConnectionError):
    """The peer went away (EOF, reset, device gone)."""


@dataclass(frozen=True)
class Endpoint:
    """A parsed endpoint."""

    kind: str  # tcp | udp | serial
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint(text: str) -> Endpoint:
    """`tcp:HOST:PORT` | `udp:HOST:PORT` | `serial:DEVICE:BAUD` | `DEVICE:BAUD`."""
    parts = text.strip().split(":")
    if parts[0] in ("tcp", "udp") and len(parts) == 3:
        try:
            port = int(parts[2])
        except ValueError:
            raise ValueError(f"bad port in endpoint {text!r}") from None
        if not 0 <= port < 65536:
            raise ValueError(f"port out of range in endpoint {text!r}")
        return Endpoint(kind=parts[0], host=parts[1] or "0.0.0.0", port=port)
    if parts[0] == "serial":
        parts = parts[1:]
    if len(parts) == 2 and parts[0].startswith("/"):
        try:
            baud = int(parts[1])
        except ValueError:
            raise ValueError(f"bad baud rate in endpoint {text!r}") from None
        return Endpoint(kind="serial", device=parts[0], baud=baud)
    raise ValueError(f"endpoint {text!r}: expected tcp:HOST:PORT, udp:HOST:PORT or serial:DEVICE:BAUD")


class Transport(Protocol):
    """A byte pipe to one peer."""

    def send(self, data: bytes) -> None:
        """Send all of `data` (raises LinkClosed)."""

    def recv(self, timeout_s: float) -> bytes:
        """Bytes available within `timeout_s` (b'' if none; raises LinkClosed on EOF)."""

    def close(self) -> None:
        """Release."""


class SocketTransport:
    """A connected TCP socket."""

    def __init__(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.setblocking(False)
        self.sock = sock

    def send(self, data: bytes) -> None:
        """Send all, waiting for room (a stalled peer for 2 s counts as gone)."""
        view = memoryview(data)
        deadline = time.monotonic() + 2.0
        while view:
            try:
                n = self.sock.send(view)
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise LinkClosed("peer not reading") from None
                select.select([], [self.sock], [], 0.05)
                continue
            except OSError as exc:
                raise LinkClosed(str(exc)) from exc
            view = view[n:]

    def recv(self, timeout_s: float) -> bytes:
        """What arrives within the timeout."""
        if timeout_s > 0.0:
            # wait first: in lockstep the answer is never there yet, and a failed recv costs a syscall and an
            # exception per tick on both sides
            r, _, _ = select.select([self.sock], [], [], timeout_s)
            if not r:
                return b""
        try:
            data = self.sock.recv(65536)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise LinkClosed(str(exc)) from exc
        if not data:
            raise LinkClosed("peer closed the connection")
        return data

    def close(self) -> None:
        """Close the socket."""
        with contextlib.suppress(OSError):
            self.sock.close()


class UdpTransport:
    """A UDP socket: bound (answers whoever sent last) or aimed at a fixed peer."""

    def __init__(self, sock: socket.socket, peer: tuple[str, int] | None = None) -> None:
        sock.setblocking(False)
        self.sock = sock
        self.peer = peer

    def send(self, data: bytes) -> None:
        """Send to the peer (dropped while no peer is known)."""
        if self.peer is None:
            return
        with contextlib.suppress(BlockingIOError, ConnectionRefusedError):
            self.sock.sendto(data, self.peer)

    def recv(self, timeout_s: float) -> bytes:
        """A datagram, if one arrives."""
        if timeout_s > 0.0:
            r, _, _ = select.select([self.sock], [], [], timeout_s)
            if not r:
                return b""
        try:
            data, addr = self.sock.recvfrom(65536)
        except (BlockingIOError, ConnectionRefusedError):
            return b""
        self.peer = addr
        return data

    def close(self) -> None:
        """Close the socket."""
        with contextlib.suppress(OSError):
            self.sock.close()


class SerialTransport:
    """A serial device, raw 8N1 at the given baud (termios)."""

    def __init__(self, device: str, baud: int) -> None:
        speed = getattr(termios, f"B{baud}", None)
        if speed is None:
            raise ValueError(f"unsupported baud rate {baud}")
        self.fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        if os.isatty(self.fd):
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            attrs[4] = attrs[5] = speed
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)

    def send(self, data: bytes) -> None:
        """Write all."""
        view = memoryview(data)
        while view:
            try:
                n = os.write(self.fd, view)
            except BlockingIOError:
                select.select([], [self.fd], [], 0.05)
                continue
            except OSError as exc:
                raise LinkClosed(str(exc)) from exc
            view = view[n:]

    def recv(self, timeout_s: float) -> bytes:
        """What arrives within the timeout."""
        if timeout_s > 0.0:
            r, _, _ = select.select([self.fd], [], [], timeout_s)
            if not r:
                return b""
        try:
            return os.read(self.fd, 65536)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise LinkClosed(str(exc)) from exc

    def close(self) -> None:
        """Close the device."""
        with contextlib.suppress(OSError):
            os.close(self.fd)


class Listener:
    """The simulator's side of an endpoint: waits for a flight computer and hands out its transport."""

    def __init__(self, endpoint: Endpoint | str) -> None:
        self.endpoint = ep = parse_endpoint(endpoint) if isinstance(endpoint, str) else endpoint
        self._server: socket.socket | None = None
        self.transport: Transport | None = None
        if ep.kind == "tcp":
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((ep.host, ep.port))
            s.listen(1)
            self._server = s
        elif ep.kind == "udp":
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((ep.host, ep.port))
            self.transport = UdpTransport(s)
        else:
            self.transport = SerialTransport(ep.device, ep.baud)

    @property
    def port(self) -> int:
        """The bound port (useful with port 0)."""
        if self._server is not None:
            return int(self._server.getsockname()[1])
        if isinstance(self.transport, UdpTransport):
            return int(self.transport.sock.getsockname()[1])
        return 0

    def wait_peer(self, timeout_s: float) -> Transport | None:
        """The connected peer's transport (accepting a TCP connection if none is up)."""
        if isinstance(self.transport, UdpTransport) and self.transport.peer is None:
            self.transport.recv(max(0.0, timeout_s))  # UDP: the peer is whoever sends first
            return self.transport if self.transport.peer is not None else None
        if self.transport is not None:
            return self.transport
        assert self._server is not None
        r, _, _ = select.select([self._server], [], [], max(0.0, timeout_s))
        if not r:
            return None
        conn, _ = self._server.accept()
        self.transport = SocketTransport(conn)
        return self.transport

    def drop_peer(self) -> None:
        """Forget a lost TCP peer (the next `wait_peer` accepts a new one). UDP/serial stay open."""
        if self._server is not None and self.transport is not None:
            self.transport.close()
            self.transport = None

    def close(self) -> None:
        """Close everything."""
        if self.transport is not None:
            self.transport.close()
            self.transport = None
        if self._server is not None:
            with contextlib.suppress(OSError):
                self._server.close()
            self._server = None


def connect(endpoint: Endpoint | str, *, timeout_s: float = 10.0) -> Transport:
    """The flight computer's side: connect (retrying until `timeout_s`)."""
    ep = parse_endpoint(endpoint) if isinstance(endpoint, str) else endpoint
    if ep.kind == "serial":
        return SerialTransport(ep.device, ep.baud)
    if ep.kind == "udp":
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        return UdpTransport(s, peer=(ep.host, ep.port))
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            sock = socket.create_connection((ep.host, ep.port), timeout=1.0)
            return SocketTransport(sock)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


class MavStream:
    """MAVLink messages over a transport, every message in and out optionally logged to a .tlog."""

    def __init__(
        self,
        transport: Transport,
        mav: Any,
        *,
        tlog: TlogWriter | None = None,
        only: frozenset[int] | None = None,
        raw: frozenset[int] = frozenset(),
    ) -> None:
        """`only`: the message ids to decode (others are dropped unread; None: all); `raw`: the ids to read as
        `wire.Values` (the tick's own messages)."""
        self.transport = transport
        self.mav = mav
        self.tlog = tlog
        self.rx_bytes = 0
        self.tx_bytes = 0
        # pymavlink's parse_buffer costs more than a lockstep tick (wire.py)
        self.parser = Parser(mav, only=only, raw=raw)

    def send(self, *msgs: MAVLinkMessage | Packed) -> None:
        """Pack and send messages in one write."""
        mav = self.mav
        bufs = []
        for m in msgs:
            bufs.append(frame(mav, m))
            mav.seq = (mav.seq + 1) % 256  # pack() uses the sequence number; advancing it is ours to do
        if self.tlog is not None:
            now = time.time()
            for b in bufs:
                self.tlog.write(b, wall_time_s=now)
        data = b"".join(bufs)
        self.tx_bytes += len(data)
        self.transport.send(data)

    def poll(self, timeout_s: float, *, spin_s: float = 0.0) -> list[Any]:
        """Messages that arrive within the timeout (raises LinkClosed); the first `spin_s` of it polled without
        sleeping, yielding the core to any other runnable process each time (`LOCKSTEP_SPIN_S`)."""
        data = b""
        if spin_s > 0.0 and timeout_s > 0.0:
            end = time.perf_counter() + min(spin_s, timeout_s)
            data = self.transport.recv(0.0)
            while not data and time.perf_counter() < end:
                os.sched_yield()
                data = self.transport.recv(0.0)
            timeout_s = 0.0 if data else max(0.0, timeout_s - spin_s)
        if not data:
            data = self.transport.recv(timeout_s)
        if not data:
            return []
        self.rx_bytes += len(data)
        msgs = self.parser.feed(data)
        if self.tlog is not None and msgs:
            now = time.time()
            for m in msgs:
                self.tlog.write(bytes(m.get_msgbuf()), wall_time_s=now)
        return [m for m in msgs if m.get_type() != "BAD_DATA"]

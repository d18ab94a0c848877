"""Asyncio MAVLink 2 connection on pymavlink's codec.

One `MavlinkConnection` owns one transport (UDP, TCP or serial) and its own
pymavlink ``MAVLink`` codec objects; nothing is shared between connections.

Receive path
------------
Bytes are framed here (find the start marker, read the length, wait for the
whole frame) and each complete frame is handed to the codec's ``decode`` (through
:class:`px4_smc.link.codec.Decoder`: the same messages and errors, faster).
Nothing raised by the codec escapes: every frame ends in exactly one counter
of `LinkStats`.  The order of checks is

1. framing: bytes before a start marker -> ``rx_garbage_bytes``; a frame cut
   short at the end of a datagram -> ``rx_truncated``; unknown incompat
   flags -> ``rx_bad_frame``;
2. decode: CRC mismatch -> ``rx_bad_crc``; unknown message id -> ``rx_unknown``
   (after 3, since its CRC cannot be checked);
3. signing (if configured): unsigned -> ``rx_unsigned_rejected`` (unless
   allowed), wrong signature -> ``rx_bad_signature``, stale or repeated
   timestamp -> ``rx_replayed``;
4. ``accept_from`` filter -> ``rx_rejected_source``;
5. delivery -> ``rx_ok``; listeners are called synchronously from the
   protocol callback, queues are filled without blocking (oldest dropped
   when full -> ``rx_queue_overflow``).

On a failed frame the parser skips the frame's declared length, as the
MAVLink C library and pymavlink's robust parser do.  UDP datagrams are parsed
on their own: a partial frame never carries over into the next datagram.

Transmit path
-------------
`MavlinkConnection.send` packs with the codec (sequence number, MAVLink 2,
signature; :func:`px4_smc.link.codec.pack`: pymavlink's bytes, faster) and hands the bytes to the transport without awaiting.  A frame
that cannot be sent (no peer yet, transport closed, write buffer over
`WRITE_BUFFER_LIMIT`, socket error) is counted in ``tx_dropped``, never raised:
a stale setpoint is worth less than the next one.
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import math
import os
import re
import socket
from collections.abc import Callable
from dataclasses import asdict, dataclass
from types import ModuleType
from typing import Any

from pymavlink.dialects.v20 import common as _common

from .codec import Decoder
from .codec import pack as _pack_frame
from .signing import SignatureVerifier, SigningConfig, signing_timestamp_now
from .url import LOOPBACK, Endpoint, parse_url

__all__ = [
    "LinkStats",
    "LinkClosedError",
    "MavlinkConnection",
    "open_connection",
    "message_is_finite",
    "WRITE_BUFFER_LIMIT",
]

logger = logging.getLogger(__name__)

#: Frames are dropped rather than queued once a transport buffers this many bytes.
WRITE_BUFFER_LIMIT = 64 * 1024
#: At most this many udpin peers are remembered (oldest forgotten first).
MAX_UDP_PEERS = 16
#: Receive buffer of a UDP link (bytes): the largest UDP datagram (65535 bytes with its header) fits.
UDP_RECV_MAX = 64 * 1024

_MARKER = re.compile(rb"[\xfd\xfe]")
_STX_V2 = 0xFD
_STX_V1 = 0xFE
_CLOSED = object()

MessageType = str | int | type | None
Listener = Callable[[Any], None]


@dataclass(slots=True)
class LinkStats:
    """Counters of one connection (mutable; read them, don't write them)."""

    rx_ok: int = 0
    rx_bytes: int = 0
    rx_garbage_bytes: int = 0
    rx_truncated: int = 0
    rx_bad_frame: int = 0
    rx_bad_crc: int = 0
    rx_unknown: int = 0
    rx_unsigned_rejected: int = 0
    rx_bad_signature: int = 0
    rx_replayed: int = 0
    rx_rejected_source: int = 0
    rx_queue_overflow: int = 0
    rx_callback_errors: int = 0
    tx: int = 0
    tx_bytes: int = 0
    tx_dropped: int = 0
    io_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        """Return a snapshot of all counters."""
        return asdict(self)


class LinkClosedError(ConnectionError):
    """Raised by `MavlinkConnection.recv` once the connection is closed."""


def message_is_finite(msg: Any) -> bool:
    """Tell whether every float field (arrays included) of a message is finite.

    Parameters
    ----------
    msg : pymavlink MAVLink_message

    Returns
    -------
    bool
        False if any float field is NaN or infinite.
    """
    isfinite = math.isfinite
    for name in msg.get_fieldnames():
        value = getattr(msg, name)
        if type(value) is float:
            if not isfinite(value):
                return False
        elif type(value) is list:
            for item in value:
                if type(item) is float and not isfinite(item):
                    return False
    return True


class MavlinkConnection:
    """An open MAVLink 2 link.  Create it with `open_connection`.

    Attributes
    ----------
    endpoint : Endpoint
        What was opened.
    stats : LinkStats
        Receive and transmit counters.
    mav : pymavlink MAVLink
        The transmit codec; use its ``*_encode`` methods to build messages,
        e.g. ``conn.send(conn.mav.heartbeat_encode(...))``.
    """

    def __init__(
        self,
        endpoint: Endpoint,
        *,
        source_system: int,
        source_component: int,
        signing: SigningConfig | None = None,
        accept_from: tuple[int, int] | None = None,
        dialect: ModuleType | None = None,
        queue_size: int = 256,
    ) -> None:
        if not 1 <= source_system <= 255 or not 1 <= source_component <= 255:
            raise ValueError("source_system and source_component must be 1..255")
        if accept_from is not None and (len(accept_from) != 2 or not all(0 <= v <= 255 for v in accept_from)):
            raise ValueError("accept_from must be (sysid, compid), each 0..255 (0 = any)")
        if queue_size < 1:
            raise ValueError("queue_size must be >= 1")
        self.endpoint = endpoint
        self.stats = LinkStats()
        self._dialect = dialect or _common
        self.mav = self._dialect.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        # Separate codec for decoding, with pymavlink's own signature check off.
        self._decoder = self._dialect.MAVLink(None)
        # pymavlink's decode, with a fast path for well-formed MAVLink 2 frames (px4_smc.link.codec)
        self._decode = Decoder(self._decoder, self._dialect).decode
        self._signing = signing
        self._verifier: SignatureVerifier | None = None
        if signing is not None:
            state = self.mav.signing
            state.secret_key = signing.key
            state.link_id = signing.link_id
            state.sign_outgoing = True
            state.timestamp = signing_timestamp_now()
            self._verifier = SignatureVerifier(signing.key, state)
        self._accept_from = (
            None if accept_from is None or accept_from == (0, 0) else (accept_from[0], accept_from[1])
        )
        self._queue_size = queue_size
        self._handlers: dict[str | None, tuple[Listener, ...]] = {}
        self._queues: dict[int, tuple[str | None, Listener]] = {}
        self._inbox: asyncio.Queue[Any] | None = None
        self._transport: _Transport | None = None
        self._closed = False
        self._closed_event = asyncio.Event()

    # ------------------------------------------------------------ properties
    @property
    def dialect(self) -> ModuleType:
        """The pymavlink dialect module (constants such as ``MAV_CMD_*``)."""
        return self._dialect

    @property
    def source_system(self) -> int:
        """Our system id."""
        return self.mav.srcSystem

    @property
    def source_component(self) -> int:
        """Our component id."""
        return self.mav.srcComponent

    @property
    def local_address(self) -> tuple[Any, ...] | str | None:
        """The bound local address (host, port, ...) or the serial device path."""
        return None if self._transport is None else self._transport.local_address()

    @property
    def peers(self) -> tuple[Any, ...]:
        """Remote addresses frames are sent to (udpin: every peer seen)."""
        return () if self._transport is None else self._transport.peers()

    @property
    def closed(self) -> bool:
        """True once `close` was called or the transport was lost."""
        return self._closed

    def accept_only(self, source: tuple[int, int] | None) -> None:
        """From now on, accept messages only from ``source = (sysid, compid)``.

        ``None`` or ``(0, 0)`` accepts every source again; rejected messages are
        counted in ``stats.rx_rejected_source``. A node that discovers its
        autopilot from the first HEARTBEAT narrows the link with this.
        """
        self._accept_from = None if source is None or tuple(source) == (0, 0) else (source[0], source[1])

    # ------------------------------------------------------------------ send
    def send(self, msg: Any) -> bool:
        """Encode and send one message without blocking.

        Parameters
        ----------
        msg : pymavlink MAVLink_message
            Built with ``conn.mav.<name>_encode(...)``.  Its source ids,
            sequence number and signature are set here.

        Returns
        -------
        bool
            True if the frame was handed to the operating system; False if it
            was dropped (counted in ``stats.tx_dropped``).

        Raises
        ------
        struct.error
            If a field does not fit its wire type: that is a bug of the caller.
        """
        mav = self.mav
        if self._signing is not None:
            now = signing_timestamp_now()
            if now > mav.signing.timestamp:
                mav.signing.timestamp = now
        buf = _pack_frame(msg, mav)  # the bytes of msg.pack(mav), faster
        mav.seq = (mav.seq + 1) & 0xFF
        stats = self.stats
        if self._closed or self._transport is None or not self._transport.write(buf):
            stats.tx_dropped += 1
            return False
        stats.tx += 1
        stats.tx_bytes += len(buf)
        return True

    # --------------------------------------------------------------- receive
    def subscribe(self, msg_type: MessageType = None, *, maxsize: int | None = None) -> asyncio.Queue[Any]:
        """Return a queue that receives every accepted message of one type.

        Parameters
        ----------
        msg_type : str, int, message class or None
            ``'HEARTBEAT'``, its id, or None for all messages.
        maxsize : int, optional
            Queue bound (default: the connection's ``queue_size``).  When full,
            the oldest message is dropped and ``stats.rx_queue_overflow`` counted.

        Returns
        -------
        asyncio.Queue
            Call `unsubscribe` with it when done.
        """
        key = self._type_key(msg_type)
        queue: asyncio.Queue[Any] = asyncio.Queue(maxsize or self._queue_size)
        stats = self.stats

        def sink(msg: Any) -> None:
            try:
                queue.put_nowait(msg)
            except asyncio.QueueFull:
                queue.get_nowait()
                queue.put_nowait(msg)
                stats.rx_queue_overflow += 1

        self._queues[id(queue)] = (key, sink)
        self._add_handler(key, sink)
        return queue

    def unsubscribe(self, queue: asyncio.Queue[Any]) -> None:
        """Stop filling a queue returned by `subscribe` (unknown queues are ignored)."""
        entry = self._queues.pop(id(queue), None)
        if entry is not None:
            self._remove_handler(*entry)

    def add_listener(self, callback: Listener, msg_type: MessageType = None) -> Callable[[], None]:
        """Call ``callback(msg)`` synchronously for each accepted message of a type.

        This is the lowest-latency path: the callback runs inside the
        protocol's receive callback.  It must not block; exceptions it raises
        are logged and counted in ``stats.rx_callback_errors``.

        Parameters
        ----------
        callback : callable
            ``callback(msg) -> None``.
        msg_type : str, int, message class or None
            As for `subscribe`.

        Returns
        -------
        callable
            Call it (no arguments) to remove the listener.
        """
        key = self._type_key(msg_type)
        self._add_handler(key, callback)
        return lambda: self._remove_handler(key, callback)

    async def recv(self, timeout: float | None = None) -> Any:
        """Return the next accepted message of any type.

        The queue behind `recv` is created on the first call: messages that
        arrived before it are not kept (use `subscribe` early if that matters).

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait; None waits forever.

        Raises
        ------
        TimeoutError
            If nothing arrived in time.
        LinkClosedError
            Once the connection is closed.
        """
        if self._inbox is None:
            if self._closed:
                raise LinkClosedError(f"{self.endpoint} is closed")
            self._inbox = self.subscribe(None)
        inbox = self._inbox
        if timeout is None:
            msg = await inbox.get()
        else:
            msg = await asyncio.wait_for(inbox.get(), timeout)
        if msg is _CLOSED:
            inbox.put_nowait(_CLOSED)
            raise LinkClosedError(f"{self.endpoint} is closed")
        return msg

    def __aiter__(self) -> MavlinkConnection:
        return self

    async def __anext__(self) -> Any:
        try:
            return await self.recv()
        except LinkClosedError:
            raise StopAsyncIteration from None

    # --------------------------------------------------------------- closing
    def close(self) -> None:
        """Close the transport; pending and later `recv` calls raise `LinkClosedError`."""
        if self._closed:
            return
        self._closed = True
        if self._transport is not None:
            self._transport.close()
        inbox = self._inbox
        if inbox is not None:
            if inbox.full():
                inbox.get_nowait()
            inbox.put_nowait(_CLOSED)
        self._closed_event.set()

    async def aclose(self) -> None:
        """Close and let the event loop finish the transport's shutdown."""
        self.close()
        await asyncio.sleep(0)

    async def wait_closed(self) -> None:
        """Wait until the connection is closed (by `close` or a lost transport)."""
        await self._closed_event.wait()

    async def __aenter__(self) -> MavlinkConnection:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<MavlinkConnection {self.endpoint} {state} local={self.local_address}>"

    # ------------------------------------------------------------- internals
    def _type_key(self, msg_type: MessageType) -> str | None:
        if msg_type is None:
            return None
        if isinstance(msg_type, int):
            cls = self._dialect.mavlink_map.get(msg_type)
            if cls is None:
                raise ValueError(f"message id {msg_type} is not in dialect {self._dialect.__name__}")
            return cls.msgname
        if isinstance(msg_type, type):
            msg_type = msg_type.msgname
        if not hasattr(self._dialect, f"MAVLINK_MSG_ID_{msg_type}"):
            raise ValueError(f"unknown message type {msg_type!r}")
        return msg_type

    def _add_handler(self, key: str | None, handler: Listener) -> None:
        self._handlers[key] = self._handlers.get(key, ()) + (handler,)

    def _remove_handler(self, key: str | None, handler: Listener) -> None:
        handlers = list(self._handlers.get(key, ()))
        if handler in handlers:
            handlers.remove(handler)
        if handlers:
            self._handlers[key] = tuple(handlers)
        else:
            self._handlers.pop(key, None)

    def _feed(self, buf: bytes | bytearray, final: bool) -> tuple[int, bool]:
        """Parse complete frames from ``buf``.

        Returns the number of bytes consumed and whether any frame was
        authentic (good CRC and, if signing, good signature).  With ``final``
        (a datagram) a trailing partial frame is counted and consumed.
        """
        stats = self.stats
        n = len(buf)
        i = 0
        authentic = False
        while i < n:
            b = buf[i]
            if b != _STX_V2 and b != _STX_V1:
                found = _MARKER.search(buf, i)
                j = n if found is None else found.start()
                stats.rx_garbage_bytes += j - i
                i = j
                continue
            if b == _STX_V2:
                if n - i < 3:
                    break
                flen = buf[i + 1] + (25 if buf[i + 2] & 1 else 12)
            else:
                if n - i < 2:
                    break
                flen = buf[i + 1] + 8
            if n - i < flen:
                break
            try:
                authentic |= self._handle_frame(bytearray(buf[i : i + flen]))
            except Exception:  # a bug here must not kill the link (asyncio closes streams on it)
                stats.rx_bad_frame += 1
                logger.exception("MAVLink frame handling failed")
            i += flen
        if final and i < n:
            stats.rx_truncated += 1
            i = n
        return i, authentic

    def _handle_frame(self, frame: bytearray) -> bool:
        stats = self.stats
        if frame[0] == _STX_V2:
            flags = frame[2]
            if flags & 0xFE:
                stats.rx_bad_frame += 1
                return False
            signed = flags & 1
            sysid, compid = frame[5], frame[6]
        else:
            signed = 0
            sysid, compid = frame[3], frame[4]
        try:
            msg = self._decode(frame)
        except Exception as exc:  # pymavlink raises its MAVError (and could raise others)
            if "CRC" in str(exc):
                stats.rx_bad_crc += 1
            else:
                stats.rx_bad_frame += 1
            return False
        verifier = self._verifier
        if verifier is not None:
            if signed:
                failure = verifier.check(frame, sysid, compid)
                if failure is not None:
                    if failure == "replayed":
                        stats.rx_replayed += 1
                    else:
                        stats.rx_bad_signature += 1
                    return False
                msg._signed = True
                msg._link_id = frame[-13]
            elif not self._signing.allow_unsigned:  # type: ignore[union-attr]
                stats.rx_unsigned_rejected += 1
                return False
        if msg._header.msgId < 0:  # MAVLink_unknown / bad data carry negative ids
            stats.rx_unknown += 1
            return False
        accept = self._accept_from
        if accept is not None and ((accept[0] and sysid != accept[0]) or (accept[1] and compid != accept[1])):
            stats.rx_rejected_source += 1
            return True
        stats.rx_ok += 1
        handlers = self._handlers
        for key in (msg._type, None):
            listeners = handlers.get(key)
            if listeners:
                for listener in listeners:
                    try:
                        listener(msg)
                    except Exception:
                        stats.rx_callback_errors += 1
                        logger.exception("MAVLink listener %r failed on %s", listener, msg._type)
        return True

    def _transport_lost(self, exc: BaseException | None) -> None:
        if exc is not None:
            self.stats.io_errors += 1
            logger.warning("MAVLink link %s lost: %s", self.endpoint, exc)
        self.close()


# ---------------------------------------------------------------- transports
class _Transport:
    """Interface between a connection and its asyncio transport(s)."""

    def write(self, data: bytes) -> bool:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def local_address(self) -> Any:
        raise NotImplementedError

    def peers(self) -> tuple[Any, ...]:
        return ()


class _UdpProtocol(asyncio.DatagramProtocol, _Transport):
    """udpin (``remote`` None) or udpout (fixed ``remote``).

    udpin sends each frame to every peer that has sent it an authentic frame
    (good CRC and, with signing, good signature), at most `MAX_UDP_PEERS`.
    Both accept datagrams from any address: use signing or ``accept_from``
    to restrict who is listened to.
    """

    def __init__(self, conn: MavlinkConnection, remote: tuple[Any, ...] | None) -> None:
        self._conn = conn
        self._remote = remote
        self._peers: dict[tuple[Any, ...], None] = {}
        self._transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]
        if getattr(transport, "max_size", 0) > UDP_RECV_MAX:
            # asyncio's selector transport receives into a 256 KiB buffer: above glibc's default mmap
            # threshold (128 KiB) that is an mmap, mremap and munmap per datagram (a loopback round trip
            # 77 us instead of 27.5 us). Where earlier large frees have raised the threshold, as in
            # px4-smc fly's process (strace: no mmap per datagram), it costs nothing either way. A UDP
            # datagram never exceeds 65535 bytes, so none is cut.
            transport.max_size = UDP_RECV_MAX  # type: ignore[attr-defined]

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        conn = self._conn
        conn.stats.rx_bytes += len(data)
        peers = self._peers
        new = self._remote is None and addr not in peers
        if new:
            # tentatively a peer while the listeners run, so that a reply sent from inside them
            # (a COMMAND_ACK, a PARAM_VALUE) reaches a new peer's first request too
            peers[addr] = None
        _, authentic = conn._feed(data, True)
        if new:
            if not authentic:
                peers.pop(addr, None)
            elif len(peers) > MAX_UDP_PEERS:
                del peers[next(iter(peers))]

    def error_received(self, exc: Exception) -> None:
        self._conn.stats.io_errors += 1

    def connection_lost(self, exc: Exception | None) -> None:
        self._conn._transport_lost(exc)

    def write(self, data: bytes) -> bool:
        transport = self._transport
        if transport is None or transport.is_closing():
            return False
        if transport.get_write_buffer_size() > WRITE_BUFFER_LIMIT:
            return False
        if self._remote is not None:
            transport.sendto(data, self._remote)
            return True
        if not self._peers:
            return False
        for peer in self._peers:
            transport.sendto(data, peer)
        return True

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()

    def local_address(self) -> Any:
        return None if self._transport is None else self._transport.get_extra_info("sockname")

    def peers(self) -> tuple[Any, ...]:
        return (self._remote,) if self._remote is not None else tuple(self._peers)


class _StreamProtocol(asyncio.Protocol):
    """One byte stream (a TCP connection or a serial port) feeding a connection."""

    def __init__(self, conn: MavlinkConnection, on_lost: Callable[[_StreamProtocol, Exception | None], None]) -> None:
        self._conn = conn
        self._on_lost = on_lost
        self._buf = bytearray()
        self.transport: asyncio.WriteTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def data_received(self, data: bytes) -> None:
        conn = self._conn
        conn.stats.rx_bytes += len(data)
        buf = self._buf
        if buf:
            buf += data
            consumed, _ = conn._feed(buf, False)
            del buf[:consumed]
        else:
            consumed, _ = conn._feed(data, False)
            if consumed < len(data):
                buf += data[consumed:]

    def eof_received(self) -> bool | None:
        return None  # close the transport

    def connection_lost(self, exc: Exception | None) -> None:
        self._on_lost(self, exc)

    def write(self, data: bytes) -> bool:
        transport = self.transport
        if transport is None or transport.is_closing():
            return False
        if transport.get_write_buffer_size() > WRITE_BUFFER_LIMIT:
            return False
        transport.write(data)
        return True


class _TcpClient(_Transport):
    def __init__(self, conn: MavlinkConnection) -> None:
        self.stream = _StreamProtocol(conn, lambda _s, exc: conn._transport_lost(exc))

    def write(self, data: bytes) -> bool:
        return self.stream.write(data)

    def close(self) -> None:
        if self.stream.transport is not None:
            self.stream.transport.close()

    def local_address(self) -> Any:
        t = self.stream.transport
        return None if t is None else t.get_extra_info("sockname")

    def peers(self) -> tuple[Any, ...]:
        t = self.stream.transport
        return () if t is None else (t.get_extra_info("peername"),)


class _TcpServer(_Transport):
    def __init__(self, conn: MavlinkConnection) -> None:
        self._conn = conn
        self._clients: dict[_StreamProtocol, None] = {}
        self.server: asyncio.AbstractServer | None = None

    def new_client(self) -> _StreamProtocol:
        stream = _StreamProtocol(self._conn, self._client_lost)
        self._clients[stream] = None
        return stream

    def _client_lost(self, stream: _StreamProtocol, exc: Exception | None) -> None:
        self._clients.pop(stream, None)
        if exc is not None:
            self._conn.stats.io_errors += 1

    def write(self, data: bytes) -> bool:
        sent = False
        for client in self._clients:
            sent |= client.write(data)
        return sent

    def close(self) -> None:
        if self.server is not None:
            self.server.close()
        for client in list(self._clients):
            if client.transport is not None:
                client.transport.close()

    def local_address(self) -> Any:
        if self.server is None or not self.server.sockets:
            return None
        return self.server.sockets[0].getsockname()

    def peers(self) -> tuple[Any, ...]:
        return tuple(c.transport.get_extra_info("peername") for c in self._clients if c.transport)


class _Serial(_Transport):
    """A serial port opened and configured by pyserial, driven by asyncio pipe transports (POSIX)."""

    def __init__(self, conn: MavlinkConnection, device: str) -> None:
        self._device = device
        self._serial: Any = None
        self.stream = _StreamProtocol(conn, lambda _s, exc: conn._transport_lost(exc))
        self._writer: asyncio.WriteTransport | None = None

    async def open(self, baud: int) -> None:
        try:
            import serial  # type: ignore[import-not-found]
        except ImportError:
            raise RuntimeError(f"serial://{self._device} needs pyserial: pip install pyserial") from None
        self._serial = serial.Serial(self._device, baud, timeout=0, write_timeout=0, exclusive=True)
        loop = asyncio.get_running_loop()
        fd = self._serial.fileno()
        rfile = os.fdopen(os.dup(fd), "rb", buffering=0)
        wfile = os.fdopen(os.dup(fd), "wb", buffering=0)
        await loop.connect_read_pipe(lambda: self.stream, rfile)
        self._writer, _ = await loop.connect_write_pipe(asyncio.BaseProtocol, wfile)

    def write(self, data: bytes) -> bool:
        writer = self._writer
        if writer is None or writer.is_closing() or writer.get_write_buffer_size() > WRITE_BUFFER_LIMIT:
            return False
        writer.write(data)
        return True

    def close(self) -> None:
        if self.stream.transport is not None:
            self.stream.transport.close()
        if self._writer is not None:
            self._writer.close()
        if self._serial is not None:
            self._serial.close()

    def local_address(self) -> Any:
        return self._device


# ------------------------------------------------------------------- opening
async def open_connection(
    url: str | Endpoint,
    *,
    source_system: int,
    source_component: int,
    signing: SigningConfig | None = None,
    accept_from: tuple[int, int] | None = None,
    dialect: ModuleType | None = None,
    queue_size: int = 256,
) -> MavlinkConnection:
    """Open a MAVLink 2 connection.

    Parameters
    ----------
    url : str or Endpoint
        See `px4_smc.link.url` for the accepted forms.
    source_system, source_component : int
        Our MAVLink ids (1..255).
    signing : SigningConfig, optional
        Sign outgoing frames and reject unsigned or wrongly signed ones.
    accept_from : (int, int), optional
        Deliver only messages from this (system, component); 0 matches any.
        Others are counted in ``stats.rx_rejected_source``.
    dialect : module, optional
        A pymavlink v20 dialect module; default ``pymavlink.dialects.v20.common``.
    queue_size : int
        Default bound of `MavlinkConnection.subscribe` queues.

    Returns
    -------
    MavlinkConnection

    Raises
    ------
    ValueError
        For a bad URL or ids.
    OSError
        If the socket cannot be bound or connected.
    RuntimeError
        For ``serial://`` without pyserial.
    """
    endpoint = url if isinstance(url, Endpoint) else parse_url(url)
    conn = MavlinkConnection(
        endpoint,
        source_system=source_system,
        source_component=source_component,
        signing=signing,
        accept_from=accept_from,
        dialect=dialect,
        queue_size=queue_size,
    )
    loop = asyncio.get_running_loop()
    kind = endpoint.kind
    if kind == "udpin":
        udp = _UdpProtocol(conn, None)
        await loop.create_datagram_endpoint(lambda: udp, local_addr=(endpoint.host, endpoint.port))
        conn._transport = udp
    elif kind == "udpout":
        infos = await loop.getaddrinfo(endpoint.host, endpoint.port, type=socket.SOCK_DGRAM)
        if not infos:
            raise OSError(f"cannot resolve {endpoint.host!r}")
        family, _, _, _, remote = infos[0]
        bind_host = endpoint.bind_host
        if bind_host is None:
            loopback = ipaddress.ip_address(remote[0]).is_loopback
            if family == socket.AF_INET6:
                bind_host = "::1" if loopback else "::"
            else:
                bind_host = LOOPBACK if loopback else "0.0.0.0"
        udp = _UdpProtocol(conn, remote)
        await loop.create_datagram_endpoint(
            lambda: udp, local_addr=(bind_host, endpoint.bind_port or 0), family=family
        )
        conn._transport = udp
    elif kind == "tcpout":
        client = _TcpClient(conn)
        await loop.create_connection(lambda: client.stream, endpoint.host, endpoint.port)
        conn._transport = client
    elif kind == "tcpin":
        server = _TcpServer(conn)
        server.server = await loop.create_server(server.new_client, endpoint.host, endpoint.port)
        conn._transport = server
    elif kind == "serial":
        ser = _Serial(conn, endpoint.device)
        try:
            await ser.open(endpoint.baud)
        except BaseException:
            ser.close()
            raise
        conn._transport = ser
    else:  # pragma: no cover - Endpoint built by hand
        raise ValueError(f"unknown endpoint kind {kind!r}")
    return conn

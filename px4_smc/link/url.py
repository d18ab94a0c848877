"""MAVSDK-style connection URLs.

Accepted forms (``HOST`` may be a name, an IPv4 address or a bracketed IPv6
address such as ``[::1]``):

==============================================  =====================================
``udpin://HOST:PORT``                           bind ``HOST:PORT``, reply to every peer seen;
                                                an empty ``HOST`` means ``127.0.0.1``
``udpout://HOST:PORT[?bind=[LHOST]:LPORT]``     send to ``HOST:PORT`` from an ephemeral
                                                (or the given) local port
``tcpin://HOST:PORT``                           listen for TCP clients; empty ``HOST`` = loopback
``tcpout://HOST:PORT``                          connect to a TCP server
``serial:///dev/ttyX[:BAUD]``                   serial port (pyserial), ``BAUD`` defaults to 57600
``udp://[HOST][:PORT]``                         MAVSDK's older form of ``udpin``; an empty
                                                ``HOST`` means all interfaces (``0.0.0.0``),
                                                as in MAVSDK, and ``PORT`` defaults to 14540
``tcp://HOST[:PORT]``                           MAVSDK's older form of ``tcpout``, port 5760
==============================================  =====================================

Port 0 is allowed where we bind (``udpin``, ``tcpin``, ``bind=``): the
operating system then picks a free port, readable afterwards from
``MavlinkConnection.local_address``.
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass

__all__ = ["Endpoint", "parse_url", "LOOPBACK", "non_loopback_bind"]

LOOPBACK = "127.0.0.1"
_DEFAULT_BAUD = 57600
_HOSTNAME = re.compile(r"[A-Za-z0-9_]([A-Za-z0-9_.-]*[A-Za-z0-9_])?\Z")
_USAGE = ("expected udpin://HOST:PORT, udpout://HOST:PORT, tcpin://HOST:PORT, "
          "tcpout://HOST:PORT or serial:///dev/ttyX:BAUD")


@dataclass(frozen=True, slots=True)
class Endpoint:
    """A parsed connection URL.

    Attributes
    ----------
    kind : str
        One of ``'udpin'``, ``'udpout'``, ``'tcpin'``, ``'tcpout'``, ``'serial'``.
    host : str
        Bind host (``udpin``, ``tcpin``) or remote host (``udpout``, ``tcpout``).
    port : int
        Bind port or remote port; 0 for ``serial``.
    device : str
        Serial device path (``serial`` only).
    baud : int
        Serial baud rate (``serial`` only).
    bind_host : str or None
        ``udpout`` only: local host to bind; None lets ``open_connection`` choose
        loopback for a loopback remote and the wildcard address otherwise.
    bind_port : int or None
        ``udpout`` only: local port to bind; None (or 0) means ephemeral.
    """

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0
    bind_host: str | None = None
    bind_port: int | None = None

    @property
    def url(self) -> str:
        """The canonical URL of this endpoint."""
        if self.kind == "serial":
            return f"serial://{self.device}:{self.baud}"
        url = f"{self.kind}://{_join(self.host, self.port)}"
        if self.bind_port is not None or self.bind_host is not None:
            url += f"?bind={_join(self.bind_host or '', self.bind_port or 0)}"
        return url

    def __str__(self) -> str:
        return self.url


def parse_url(url: str) -> Endpoint:
    """Parse a MAVSDK-style connection URL.

    Parameters
    ----------
    url : str
        For example ``'udpin://127.0.0.1:14540'`` or ``'serial:///dev/ttyUSB0:921600'``.

    Returns
    -------
    Endpoint

    Raises
    ------
    ValueError
        With a one-line message naming the URL and what is wrong with it.
    """
    if not isinstance(url, str):
        raise ValueError(f"bad MAVLink URL {url!r}: not a string; {_USAGE}")
    try:
        return _parse(url.strip())
    except ValueError as exc:
        raise ValueError(f"bad MAVLink URL {url!r}: {exc}; {_USAGE}") from None


def _parse(url: str) -> Endpoint:
    scheme, sep, rest = url.partition("://")
    if not sep:
        raise ValueError("missing '://'")
    scheme = scheme.lower()
    if scheme == "serial":
        return _parse_serial(rest)
    rest, _, query = rest.partition("?")
    if query and scheme != "udpout":
        raise ValueError(f"{scheme}:// takes no '?' options")
    if scheme in ("udpin", "tcpin"):
        host, port = _split_hostport(rest, default_port=None)
        return Endpoint(scheme, host or LOOPBACK, port)
    if scheme == "udp":
        host, port = _split_hostport(rest, default_port=14540)
        return Endpoint("udpin", host or "0.0.0.0", port)
    if scheme in ("udpout", "tcpout", "tcp"):
        host, port = _split_hostport(rest, default_port=5760 if scheme == "tcp" else None)
        if not host:
            raise ValueError("remote host missing")
        if port == 0:
            raise ValueError("remote port must be 1..65535")
        if scheme != "udpout":
            return Endpoint("tcpout", host, port)
        bind_host = bind_port = None
        if query:
            key, eq, value = query.partition("=")
            if key != "bind" or not eq:
                raise ValueError(f"unknown option {query!r} (only bind=[HOST]:PORT)")
            bhost, bind_port = _split_hostport(value, default_port=None)
            bind_host = bhost or None
        return Endpoint("udpout", host, port, bind_host=bind_host, bind_port=bind_port)
    raise ValueError(f"unknown scheme {scheme!r}")


def _is_loopback_host(host: str) -> bool:
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: may resolve to any interface


def non_loopback_bind(endpoint: Endpoint) -> str | None:
    """The local address ``endpoint`` would bind beyond loopback, or None.

    ``udpin`` / ``tcpin`` bind their host; ``udpout`` binds its ``bind=`` host
    when one is given (otherwise loopback for a loopback remote).  The CLI
    refuses such URLs unless ``--allow-remote`` is given, so that a vehicle or
    node is reachable from the network only on purpose.
    """
    if endpoint.kind in ("udpin", "tcpin"):
        return None if _is_loopback_host(endpoint.host) else endpoint.host
    if endpoint.kind == "udpout" and endpoint.bind_host is not None:
        return None if _is_loopback_host(endpoint.bind_host) else endpoint.bind_host
    return None


def _parse_serial(rest: str) -> Endpoint:
    device, colon, baud_s = rest.rpartition(":")
    if not colon or not (baud_s.isascii() and baud_s.isdigit()):
        if colon and baud_s:
            raise ValueError(f"baud rate {baud_s!r} is not a number")
        device, baud_s = (device if colon else rest), str(_DEFAULT_BAUD)
    if not device or any(c.isspace() for c in device) or "?" in device:
        raise ValueError("serial device path missing or malformed")
    baud = int(baud_s)
    if not 50 <= baud <= 20_000_000:
        raise ValueError(f"baud rate {baud} out of range")
    return Endpoint("serial", device=device, baud=baud)


def _split_hostport(text: str, *, default_port: int | None) -> tuple[str, int]:
    if text.startswith("["):
        host, bracket, tail = text[1:].partition("]")
        if not bracket:
            raise ValueError("unclosed '[' in IPv6 address")
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise ValueError(f"{host!r} is not an IPv6 address") from None
        if tail and not tail.startswith(":"):
            raise ValueError(f"unexpected {tail!r} after ']'")
        port_s = tail[1:] if tail else None
    else:
        host, colon, port_s = text.rpartition(":")
        if not colon:
            host, port_s = text, None
        if ":" in host:
            raise ValueError("IPv6 addresses must be bracketed, e.g. [::1]:14540")
        if host and not _HOSTNAME.match(host):
            raise ValueError(f"malformed host {host!r}")
    if port_s is None or port_s == "":
        if default_port is None:
            raise ValueError("port missing")
        return host, default_port
    if not (port_s.isascii() and port_s.isdigit()) or int(port_s) > 65535:
        raise ValueError(f"port {port_s!r} is not 0..65535")
    return host, int(port_s)


def _join(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"

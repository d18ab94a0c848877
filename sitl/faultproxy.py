"""A loopback UDP proxy that impairs a MAVLink link: loss, delay, jitter, reordering, duplication, corruption.

Put it between the offboard node and a vehicle (the fake one of ``sitl/`` or a
PX4 SITL instance)::

    async with FaultProxy(listen_port=0, target=("127.0.0.1", 14580),
                          loss=0.2, delay=0.05, jitter=0.025, seed=1) as proxy:
        node_url = f"udpout://127.0.0.1:{proxy.listen_port}"
        ...
        proxy.blackout(start=3.0, duration=2.0)   # 2 s of silence, 3 s from now
        print(proxy.stats.as_dict())

or from a shell::

    python -m sitl.faultproxy --listen 14590 --target 127.0.0.1:14580 \
        --loss 0.2 --delay 0.05 --jitter 0.025 --seed 1

Topology
--------
One UDP socket, bound to loopback.  A datagram that comes from ``target`` goes
*down* to the client (the last address that sent anything else); any other
datagram goes *up* to ``target``.  The target therefore sees the proxy as its
peer, which is what a ``udpin`` MAVLink endpoint expects.

Impairments
-----------
Each direction has its own :class:`Impairment` and its own random generator
(``random.Random`` seeded from ``seed`` and the direction), so the fate of the
n-th datagram of a direction depends only on the seed and n, never on timing
or on the other direction.  Per datagram, in this order:

1. blackout window -> dropped (``blackout_dropped``);
2. ``loss`` -> dropped (``dropped``);
3. ``corrupt`` -> 1 to ``corrupt_max_bytes`` bytes XORed with a non-zero value;
4. ``duplicate`` -> a second copy, with its own delay;
5. each copy is held ``delay + U(-jitter, +jitter)`` seconds (at least 0);
   with probability ``reorder`` it is held ``reorder_delay`` longer, so later
   datagrams overtake it.

``reordered`` counts datagrams actually delivered after a later one.
"""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import random
import signal
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

__all__ = ["Impairment", "ChannelStats", "ProxyStats", "Channel", "FaultProxy", "main"]

LOOPBACK = "127.0.0.1"
UP = "up"
DOWN = "down"


@dataclass(frozen=True)
class Impairment:
    """What one direction of the proxy does to datagrams.

    Attributes
    ----------
    loss : float
        Probability a datagram is dropped, in [0, 1].
    delay : float
        Mean one-way delay added (s).
    jitter : float
        Half-width of the uniform delay spread (s): delay is ``delay + U(-jitter, jitter)``, at least 0.
    duplicate : float
        Probability a datagram is sent twice, in [0, 1].
    reorder : float
        Probability a copy is held ``reorder_delay`` longer than its delay, in [0, 1].
    reorder_delay : float
        Extra hold of a reordered copy (s).
    corrupt : float
        Probability a datagram has bytes flipped, in [0, 1].
    corrupt_max_bytes : int
        At most this many bytes are flipped in a corrupted datagram (at least 1).
    """

    loss: float = 0.0
    delay: float = 0.0
    jitter: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_delay: float = 0.02
    corrupt: float = 0.0
    corrupt_max_bytes: int = 3

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder", "corrupt"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name}: expected a probability in [0, 1], got {v!r}")
        for name in ("delay", "jitter", "reorder_delay"):
            v = getattr(self, name)
            if not 0.0 <= v < 3600.0:
                raise ValueError(f"{name}: expected seconds in [0, 3600), got {v!r}")
        if self.corrupt_max_bytes < 1:
            raise ValueError("corrupt_max_bytes: expected >= 1")


@dataclass
class ChannelStats:
    """Counters of one direction (read them, don't write them)."""

    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    blackout_dropped: int = 0
    duplicated: int = 0
    corrupted: int = 0
    reordered: int = 0
    send_errors: int = 0
    bytes_received: int = 0
    bytes_forwarded: int = 0
    delay_sum: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class ProxyStats:
    """Counters of both directions."""

    up: ChannelStats = field(default_factory=ChannelStats)
    down: ChannelStats = field(default_factory=ChannelStats)
    no_client: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"up": self.up.as_dict(), "down": self.down.as_dict(), "no_client": self.no_client}


class Channel:
    """The decisions of one direction, separated from I/O so they can be tested and replayed.

    Parameters
    ----------
    impairment : Impairment
    seed : int or None
        Seeds this channel's ``random.Random``.
    """

    def __init__(self, impairment: Impairment, seed: int | None) -> None:
        self.impairment = impairment
        self.rng = random.Random(seed)
        self.stats = ChannelStats()
        self._next_index = 0
        self._max_delivered = -1
        self._delivered: set[int] = set()

    def plan(self, data: bytes, blacked_out: bool = False) -> list[tuple[float, int, bytes]]:
        """Decide the fate of one datagram.

        Returns
        -------
        list of (delay_s, index, payload)
            Zero, one or two copies to deliver; ``index`` is the datagram's
            arrival number in this direction.
        """
        imp = self.impairment
        rng = self.rng
        st = self.stats
        index = self._next_index
        self._next_index += 1
        st.received += 1
        st.bytes_received += len(data)
        # draw every random number every time so the stream stays aligned whatever the outcome
        u_loss = rng.random()
        u_corrupt = rng.random()
        u_dup = rng.random()
        if blacked_out:
            st.blackout_dropped += 1
            return []
        if u_loss < imp.loss:
            st.dropped += 1
            return []
        if u_corrupt < imp.corrupt and data:
            buf = bytearray(data)
            for _ in range(rng.randint(1, min(imp.corrupt_max_bytes, len(buf)))):
                buf[rng.randrange(len(buf))] ^= rng.randint(1, 255)
            data = bytes(buf)
            st.corrupted += 1
        copies = 1
        if u_dup < imp.duplicate:
            copies = 2
            st.duplicated += 1
        out = []
        for _ in range(copies):
            d = imp.delay + (rng.uniform(-imp.jitter, imp.jitter) if imp.jitter else 0.0)
            if imp.reorder and rng.random() < imp.reorder:
                d += imp.reorder_delay
            out.append((max(0.0, d), index, data))
        return out

    def delivered(self, index: int, nbytes: int, delay: float) -> None:
        """Account for one copy handed to the socket."""
        st = self.stats
        st.forwarded += 1
        st.bytes_forwarded += nbytes
        st.delay_sum += delay
        if index < self._max_delivered and index not in self._delivered:
            st.reordered += 1
        self._delivered.add(index)
        if len(self._delivered) > 4096:  # keep memory bounded: forget the old ones
            lo = self._max_delivered - 2048
            self._delivered = {i for i in self._delivered if i >= lo}
        if index > self._max_delivered:
            self._max_delivered = index


def _check_loopback(host: str) -> None:
    try:
        ok = ipaddress.ip_address(host).is_loopback
    except ValueError:
        ok = host == "localhost"
    if not ok:
        raise ValueError(f"FaultProxy binds loopback only, got {host!r}")


class FaultProxy(asyncio.DatagramProtocol):
    """An impairing UDP proxy on loopback.

    Parameters
    ----------
    listen_port : int
        Port to bind on ``listen_host`` (0 = any free port; see `listen_port` after start).
    target : (str, int)
        Where *up* datagrams go.
    up, down : Impairment, optional
        Per-direction impairments; default: the ones built from the keyword
        rates below, the same both ways.
    loss, delay, jitter, duplicate, reorder, corrupt : float
        Shorthand for an `Impairment` applied to both directions.
    seed : int, optional
        Seeds both directions (up with ``2 seed``, down with ``2 seed + 1``).
    listen_host : str
        A loopback address (anything else raises ValueError).
    """

    def __init__(
        self,
        listen_port: int = 0,
        target: tuple[str, int] = (LOOPBACK, 14580),
        *,
        up: Impairment | None = None,
        down: Impairment | None = None,
        loss: float = 0.0,
        delay: float = 0.0,
        jitter: float = 0.0,
        duplicate: float = 0.0,
        reorder: float = 0.0,
        corrupt: float = 0.0,
        seed: int | None = None,
        listen_host: str = LOOPBACK,
    ) -> None:
        _check_loopback(listen_host)
        both = Impairment(loss=loss, delay=delay, jitter=jitter, duplicate=duplicate, reorder=reorder,
                          corrupt=corrupt)
        self._listen = (listen_host, int(listen_port))
        self.target = (str(target[0]), int(target[1]))
        base = None if seed is None else 2 * int(seed)
        self.channels = {
            UP: Channel(up or both, None if base is None else base),
            DOWN: Channel(down or both, None if base is None else base + 1),
        }
        self.stats = ProxyStats(up=self.channels[UP].stats, down=self.channels[DOWN].stats)
        self.client: tuple[Any, ...] | None = None
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._blackouts: list[tuple[float, float, frozenset[str]]] = []
        self._pending: set[asyncio.TimerHandle] = set()

    # ---------------------------------------------------------------- control
    @property
    def listen_port(self) -> int:
        """The bound port (valid once started)."""
        if self._transport is None:
            return self._listen[1]
        return self._transport.get_extra_info("sockname")[1]

    @property
    def listen_address(self) -> tuple[str, int]:
        return (self._listen[0], self.listen_port)

    def set_impairment(self, direction: str, impairment: Impairment) -> None:
        """Change a direction's impairment on the fly (its random stream continues)."""
        self.channels[direction].impairment = impairment

    def blackout(self, start: float, duration: float, directions: tuple[str, ...] = (UP, DOWN)) -> None:
        """Drop every datagram of ``directions`` from ``start`` s from now, for ``duration`` s."""
        if duration < 0 or start < 0:
            raise ValueError("blackout: expected start >= 0 and duration >= 0")
        t0 = time.monotonic() + start
        self._blackouts.append((t0, t0 + duration, frozenset(directions)))

    def _blacked_out(self, direction: str, now: float) -> bool:
        bl = self._blackouts
        if not bl:
            return False
        hit = False
        keep = []
        for t0, t1, dirs in bl:
            if now < t1:
                keep.append((t0, t1, dirs))
                if t0 <= now and direction in dirs:
                    hit = True
        self._blackouts = keep
        return hit

    async def start(self) -> FaultProxy:
        loop = asyncio.get_running_loop()
        self._loop = loop
        await loop.create_datagram_endpoint(lambda: self, local_addr=self._listen)
        return self

    def close(self) -> None:
        for h in self._pending:
            h.cancel()
        self._pending.clear()
        if self._transport is not None:
            self._transport.close()

    async def __aenter__(self) -> FaultProxy:
        return await self.start()

    async def __aexit__(self, *exc: object) -> None:
        self.close()
        await asyncio.sleep(0)

    # ------------------------------------------------------------ protocol
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]

    def error_received(self, exc: Exception) -> None:  # e.g. ICMP port unreachable
        pass

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        if (addr[0], addr[1]) == self.target:
            direction, dest = DOWN, self.client
        else:
            self.client = addr
            direction, dest = UP, self.target
        ch = self.channels[direction]
        plan = ch.plan(data, self._blacked_out(direction, time.monotonic()))
        if dest is None:
            if plan:
                self.stats.no_client += 1
            return
        loop = self._loop
        assert loop is not None
        for d, index, payload in plan:
            if d <= 0.0:
                self._send(ch, dest, index, payload, 0.0, None)
            else:
                holder: list[asyncio.TimerHandle] = []
                h = loop.call_later(d, self._send, ch, dest, index, payload, d, holder)
                holder.append(h)
                self._pending.add(h)

    def _send(self, ch: Channel, dest: tuple[Any, ...], index: int, payload: bytes, d: float,
              holder: list[asyncio.TimerHandle] | None) -> None:
        if holder:
            self._pending.discard(holder[0])
        t = self._transport
        if t is None or t.is_closing():
            ch.stats.send_errors += 1
            return
        try:
            t.sendto(payload, dest)
        except OSError:
            ch.stats.send_errors += 1
            return
        ch.delivered(index, len(payload), d)


# ------------------------------------------------------------------- CLI
def _hostport(text: str, default_host: str = LOOPBACK) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected [host:]port, got {text!r}") from None
    if not 0 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"port out of range in {text!r}")
    return (host or default_host, p)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sitl.faultproxy",
                                description="Loopback UDP proxy that drops, delays, reorders, duplicates "
                                            "and corrupts datagrams (both directions).")
    p.add_argument("--listen", required=True, type=_hostport, help="[host:]port to bind (loopback only)")
    p.add_argument("--target", required=True, type=_hostport, help="host:port datagrams are forwarded to")
    p.add_argument("--loss", type=float, default=0.0, help="drop probability")
    p.add_argument("--delay", type=float, default=0.0, help="mean added delay (s)")
    p.add_argument("--jitter", type=float, default=0.0, help="uniform delay half-width (s)")
    p.add_argument("--duplicate", type=float, default=0.0, help="duplication probability")
    p.add_argument("--reorder", type=float, default=0.0, help="probability a datagram is held back")
    p.add_argument("--reorder-delay", type=float, default=0.02, help="extra hold of a reordered datagram (s)")
    p.add_argument("--corrupt", type=float, default=0.0, help="probability of flipping bytes")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--stats-interval", type=float, default=5.0, help="print counters every N s (0: only at exit)")
    p.add_argument("--duration", type=float, default=0.0, help="exit after N s (0: run until interrupted)")
    return p


async def _run(args: argparse.Namespace) -> dict[str, Any]:
    imp = Impairment(loss=args.loss, delay=args.delay, jitter=args.jitter, duplicate=args.duplicate,
                     reorder=args.reorder, reorder_delay=args.reorder_delay, corrupt=args.corrupt)
    proxy = FaultProxy(args.listen[1], args.target, up=imp, down=replace(imp), seed=args.seed,
                       listen_host=args.listen[0])
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, stop.set)
        except (NotImplementedError, RuntimeError):  # pragma: no cover
            pass
    async with proxy:
        print(f"faultproxy: {proxy.listen_address[0]}:{proxy.listen_port} -> "
              f"{proxy.target[0]}:{proxy.target[1]}", flush=True)
        t_end = time.monotonic() + args.duration if args.duration > 0 else None
        while not stop.is_set():
            wait = args.stats_interval if args.stats_interval > 0 else 3600.0
            if t_end is not None:
                wait = min(wait, max(0.0, t_end - time.monotonic()))
            try:
                await asyncio.wait_for(stop.wait(), wait)
            except TimeoutError:
                pass
            if t_end is not None and time.monotonic() >= t_end:
                break
            if args.stats_interval > 0 and not stop.is_set():
                print(proxy.stats.as_dict(), flush=True)
        stats = proxy.stats.as_dict()
    print(stats, flush=True)
    return stats


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        _check_loopback(args.listen[0])
        asyncio.run(_run(args))
    except (ValueError, OSError) as exc:
        print(f"faultproxy: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

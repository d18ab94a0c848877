"""The fake vehicle's asyncio endpoint: MAVLink links plus the clock around a VehicleCore.

Usage (tests, nodes)::

    from sitl import FakeVehicle

    async with FakeVehicle(urls=["udpout://127.0.0.1:PORT"], speed="lockstep") as fv:
        ...                     # fly it with any MAVLink client on udpin://127.0.0.1:PORT
        fv.core.set_disturbance(force=(1.0, 0.0, 0.0))

Clock modes (``speed``):

* ``1.0`` (default): real time; the physics (1 kHz) is run in chunks every
  ``tick`` (2 ms) of wall time to catch up with the wall clock;
* ``N``: N times faster than real time, the same way;
* ``"lockstep"``: the simulation advances in frames of ``lockstep_period``
  (20 ms = 20 physics steps), or of the whole multiple of it that the fastest enabled
  stream allows when every stream is slower (:meth:`FakeVehicle.frame_length`, at most
  :data:`MAX_FRAME_S`: a client that asks for 10 Hz telemetry gets 100 ms frames). After each frame the vehicle sends the telemetry
  due in it and then a SYSTEM_TIME whose ``time_boot_ms`` marks the end of the
  frame; it runs the next frame only when a SET_ATTITUDE_TARGET or
  SET_POSITION_TARGET_LOCAL_NED with ``time_boot_ms >=`` that mark has arrived
  (the client's answer to the frame). Everything a client sends before its
  answer is acted on before the next frame, so a client that answers every
  frame gets a deterministic flight. Before the first setpoint of the run the
  clock is held at 0 (commands are answered and a HEARTBEAT goes out every wall
  second, and at once to a link's first client); if no answer comes within ``lockstep_timeout`` (1 s of wall time), the
  vehicle free-runs in real time until the next setpoint arrives, so a client
  that stops streaming meets the offboard-loss failsafe after COM_OF_LOSS_T
  of simulation time, as on PX4. In lockstep the messages of a frame go out
  packed into as few UDP datagrams as fit (:data:`DATAGRAM_MAX` bytes each;
  every MAVLink parser reads several frames per datagram), where PX4 sends one
  message per datagram: per-datagram costs (system calls, one event-loop turn
  per datagram on the receiving side) were most of a lockstep frame's time.
"""

from __future__ import annotations

import asyncio
import logging
import math
from typing import Any, Sequence

from px4_smc.link import open_connection, parse_url
from px4_smc.link.codec import pack as pack_frame

from .core import STREAM_RATES_GCS, STREAM_RATES_ONBOARD, VehicleCore

__all__ = ["FakeVehicle", "DEFAULT_URLS", "DATAGRAM_MAX"]

logger = logging.getLogger(__name__)

#: PX4 SITL's links: the offboard API port 14540 (sent from local port 14580) and the
#: ground-station port 14550 (from 18570), on loopback.
DEFAULT_URLS = ("udpout://127.0.0.1:14540?bind=127.0.0.1:14580", "udpout://127.0.0.1:14550?bind=127.0.0.1:18570")

_SETPOINTS = ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED")
#: Largest lockstep datagram (bytes): under a 1500-byte Ethernet MTU with IP and UDP headers.
DATAGRAM_MAX = 1400
#: PARAM_VALUE messages per clock turn (PX4 on UDP: 20 per MAVLink loop).
PARAMS_PER_TURN = 20


def _send_packed(conn, msgs) -> None:
    """Send ``msgs`` on ``conn`` packed into datagrams of at most DATAGRAM_MAX bytes.

    Uses ``conn.send_many`` when the link offers it; otherwise packs with the
    connection's own codec exactly as :meth:`MavlinkConnection.send` does (sequence
    numbers, signing timestamp, counters) and writes whole datagrams.
    """
    many = getattr(conn, "send_many", None)
    if many is not None:
        many(msgs)
        return
    transport = getattr(conn, "_transport", None)
    if conn._signing is not None or transport is None or conn.closed:
        for m in msgs:
            conn.send(m)
        return
    mav, stats = conn.mav, conn.stats
    chunk: list[bytes] = []
    size = 0
    n = 0

    def flush() -> None:
        if chunk:
            data = b"".join(chunk)
            if transport.write(data):
                stats.tx += len(chunk)
                stats.tx_bytes += len(data)
            else:
                stats.tx_dropped += len(chunk)
            chunk.clear()

    for m in msgs:
        buf = pack_frame(m, mav)
        mav.seq = (mav.seq + 1) & 0xFF
        if size + len(buf) > DATAGRAM_MAX:
            flush()
            size = 0
        chunk.append(buf)
        size += len(buf)
        n += 1
    flush()
#: What changes the vehicle: filtered by ``control_from``.
_CONTROL = frozenset(("COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET", "NAMED_VALUE_FLOAT", *_SETPOINTS))


class FakeVehicle:
    """A fake PX4 vehicle on MAVLink links.

    Parameters
    ----------
    cfg : Config, optional
        Default: the shipped configs/.
    urls : sequence of str
        MAVSDK-style URLs (``udpout://HOST:PORT[?bind=H:P]``, ``udpin://``, ``tcpin://`` ...).
        A link to port 14550 gets the ground-station stream rates, others PX4's onboard rates.
    speed : float or "lockstep"
        See the module docstring.
    inner : {"px4", "smc"}
        Onboard attitude loop.
    scenario : Scenario, optional
        Wind and disturbance profiles.
    seed : int, optional
        Noise seed.
    log_dir : path-like, optional
        One ULog per flight.
    lockstep_period : float
        Lockstep frame (s), a whole number of physics steps.
    lockstep_timeout : float
        Wall time (s) to wait for a frame's answer before free-running.
    tick : float
        Wall-time chunk (s) of the real-time clock.
    signing : SigningConfig, optional
        MAVLink 2 signing on every link: outgoing frames signed, unsigned or wrongly
        signed incoming frames rejected and counted in each link's ``stats``.
    gcs_urls : sequence of str, optional
        URLs (each also in ``urls``) that get the ground-station stream rates wherever their port
        (by default only a link to port 14550 does), e.g. for a ground station on a free port.
    control_from : sequence of (int, int), optional
        Accept commands, setpoints and parameter / disturbance writes only from these
        (system, component) ids (component 0 = any); others are dropped and counted in
        ``rejected_control``. Default: from anyone, as PX4.
    **core_kw
        Passed to :class:`~sitl.core.VehicleCore` (``smc_gains``, ``log_rate``).
    """

    def __init__(self, cfg=None, *, urls: Sequence[str] = DEFAULT_URLS, speed: float | str = 1.0,
                 inner: str = "px4", scenario=None, seed: int | None = None, log_dir=None,
                 lockstep_period: float = 0.02, lockstep_timeout: float = 1.0, tick: float = 0.002,
                 signing=None, control_from: Sequence[tuple[int, int]] | None = None,
                 gcs_urls: Sequence[str] = (), **core_kw):
        if speed == "lockstep":
            self.lockstep = True
            self.speed = 1.0
        else:
            self.lockstep = False
            self.speed = float(speed)
            if not self.speed > 0:
                raise ValueError(f"speed: expected a number > 0 or 'lockstep', got {speed!r}")
        urls = list(urls) + [u for u in gcs_urls if u not in urls]
        self.endpoints = [parse_url(u) for u in urls]
        links = {}
        self._names = []
        for i, ep in enumerate(self.endpoints):
            name = f"link{i}:{ep.url}"
            self._names.append(name)
            gcs = ep.port == 14550 or ep.url in gcs_urls
            links[name] = STREAM_RATES_GCS if gcs else STREAM_RATES_ONBOARD
        self.core = VehicleCore(cfg, inner=inner, scenario=scenario, seed=seed, log_dir=log_dir, links=links,
                                **core_kw)
        self.frame_steps = max(1, int(round(lockstep_period / self.core.dt)))
        self.lockstep_timeout = float(lockstep_timeout)
        self.tick = float(tick)
        self.conns: dict[str, Any] = {}
        self.signing = signing
        self.control_from = None if control_from is None else frozenset((int(s), int(c)) for s, c in control_from)
        self.rejected_control = 0
        self._task: asyncio.Task | None = None
        self._param_backlog: list = []
        self._await_ms = -1
        self._greeted: set[str] = set()  # links whose first client got a HEARTBEAT at once (held clock)
        self._awaiting = False  # a lockstep frame went out and waits for its answer
        self._frame_wall = 0.0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._free_run = False
        self.lockstep_timeouts = 0
        self.overruns = 0
        self.frames = 0

    # ----------------------------------------------------------- lifecycle
    async def start(self) -> "FakeVehicle":
        """Open the links and start the clock."""
        for name, ep in zip(self._names, self.endpoints):
            conn = await open_connection(ep, source_system=1, source_component=1, signing=self.signing)
            self.conns[name] = conn
            conn.add_listener(lambda msg, _n=name: self._on_message(msg, _n))
        self._flush()
        self._task = asyncio.create_task(self._run_lockstep() if self.lockstep else self._run_realtime())
        return self

    async def stop(self) -> None:
        """Stop the clock, finish the log, close the links."""
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except (asyncio.CancelledError, Exception):  # noqa: BLE001
                pass
            self._task = None
        self.core.close()
        for conn in self.conns.values():
            conn.close()
        self.conns.clear()

    async def __aenter__(self) -> "FakeVehicle":
        return await self.start()

    async def __aexit__(self, *exc) -> None:
        await self.stop()

    @property
    def local_addresses(self) -> list:
        """Bound local address of each link (host, port)."""
        return [c.local_address for c in self.conns.values()]

    async def wait_sim_time(self, t: float, timeout: float = 30.0) -> None:
        """Wait until the simulation time reaches ``t`` (s); TimeoutError after ``timeout`` wall s."""
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while self.core.t < t:
            if loop.time() > end:
                raise TimeoutError(f"simulation time {self.core.t:.3f} s did not reach {t} s")
            await asyncio.sleep(0.002)

    # ----------------------------------------------------------------- I/O
    def _on_message(self, msg, name: str) -> None:
        core = self.core
        if self.control_from is not None and msg.get_type() in _CONTROL:
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if src not in self.control_from and (src[0], 0) not in self.control_from:
                self.rejected_control += 1
                return
        if core.setpoints_received == 0 and name not in self._greeted and self._task is not None:
            # the clock is held: its HEARTBEAT goes out once a wall second, and the first one went
            # nowhere if no client had sent anything yet (a udpin link learns its peers from them);
            # greet a link's first client at once instead of keeping it waiting up to a second
            self._greeted.add(name)
            core.outbox.append((core.heartbeat(), name))
        core.handle(msg, name)
        answered = False
        if self.lockstep and msg.get_type() in _SETPOINTS:
            self._free_run = False
            if self._awaiting and core.last_sp_time_boot_ms >= self._await_ms:
                self._awaiting = False
                answered = True
        if core.outbox:
            self._flush()
        if answered and self._task is not None:
            # the frame's answer is in: the next frame runs at the next event-loop turn, where a clock
            # task woken by an event would run it (the same order of frames, commands and client
            # coroutines, so the same flight), without the task's wake-up, event and timeout per frame
            self._loop.call_soon(self._answered, self.frames)

    def _pace_params(self) -> None:
        """At most PARAMS_PER_TURN PARAM_VALUE leave per clock turn, the rest wait (in order) for the next.

        PX4 sends 20 parameters per MAVLink loop on UDP (``MavlinkParametersManager::send``); the 920 of a
        PARAM_REQUEST_LIST sent at once overflowed a pymavlink client's socket (596 of 920 arrived).
        """
        core = self.core
        backlog = self._param_backlog
        if not backlog and sum(1 for m, _ in core.outbox if m.get_type() == "PARAM_VALUE") <= PARAMS_PER_TURN:
            return
        pending = backlog + [e for e in core.outbox if e[0].get_type() == "PARAM_VALUE"]
        others = [e for e in core.outbox if e[0].get_type() != "PARAM_VALUE"]
        core.outbox[:] = others + pending[:PARAMS_PER_TURN]
        self._param_backlog = pending[PARAMS_PER_TURN:]

    def _flush(self) -> None:
        core = self.core
        conns = self.conns
        self._pace_params()
        if self.lockstep and len(core.outbox) > 1:
            per: dict[str, list] = {name: [] for name in conns}
            for msg, link in core.outbox:
                if link is None:
                    for lst in per.values():
                        lst.append(msg)
                elif link in per:
                    per[link].append(msg)
            core.outbox.clear()
            for name, lst in per.items():
                if lst:
                    _send_packed(conns[name], lst)
            return
        for msg, link in core.outbox:
            if link is None:
                for c in conns.values():
                    c.send(msg)
            else:
                c = conns.get(link)
                if c is not None:
                    c.send(msg)
        core.outbox.clear()

    # --------------------------------------------------------------- clock
    async def _run_realtime(self) -> None:
        loop = asyncio.get_running_loop()
        core = self.core
        dt = core.dt
        max_lag = max(1, int(0.25 / dt))
        wall0, k0 = loop.time(), core.k
        while True:
            n = k0 + int((loop.time() - wall0) * self.speed / dt) - core.k
            if n > max_lag:  # fell behind (machine too slow): drop the backlog, keep going
                self.overruns += 1
                n = max_lag
                wall0, k0 = loop.time(), core.k + n
            if n > 0:
                core.advance(n)
            core.service()
            if core.outbox or self._param_backlog:
                self._flush()
            await asyncio.sleep(self.tick)

    def _lockstep_frame(self) -> None:
        """One lockstep frame: advance, service, send its telemetry and the SYSTEM_TIME mark.

        Run by the answer to the previous frame (:meth:`_on_message`) or, to start the frames
        and after free-running, by the clock task.
        """
        core = self.core
        core.advance(self.frame_length())
        core.service()
        self.frames += 1
        self._await_ms = core.time_boot_ms
        core.outbox.append((core.mav.system_time_encode(_EPOCH_US + core.t_us, self._await_ms), None))
        self._frame_wall = self._loop.time()
        self._flush()
        if core.last_sp_time_boot_ms >= self._await_ms:
            # answered already: a setpoint stamped ahead of the frame (a client's own clock, or a
            # forged 2^32 - 1). The next frame waits for an event-loop turn, or such a stamp would
            # run frames back to back forever without giving the loop (links, clients, stop()) one.
            self._loop.call_soon(self._answered, self.frames)
        else:
            self._awaiting = True

    def frame_length(self) -> int:
        """Physics steps of the next lockstep frame: ``lockstep_period``, or the whole multiple of it
        (up to :data:`MAX_FRAME_S`) that still lets every enabled stream out at its own rate.

        A client that asks for slower telemetry (e.g. the node while PX4 lands the vehicle, which it
        only watches) gets fewer, longer frames: the same physics steps, far fewer round trips.
        """
        base = self.frame_steps
        step_us = max(1, int(round(self.core.dt * 1e6)))
        m = self.core.scheduler.min_interval_us // (base * step_us)
        return base * int(max(1, min(m, MAX_FRAME_S * 1e6 // (base * step_us))))

    def _answered(self, frame: int) -> None:
        """Frame ``frame`` was answered: the next one (unless stopped, free-running or already run)."""
        if self._task is not None and not self._free_run and not self._awaiting and self.frames == frame:
            self._lockstep_frame()

    async def _run_lockstep(self) -> None:
        """The lockstep clock: held until the first setpoint; then frames run by their answers
        (this task starts them and watches for an answer that does not come); free-running after
        ``lockstep_timeout`` without one."""
        loop = self._loop = asyncio.get_running_loop()
        core = self.core
        last_hb = -math.inf  # the first HEARTBEAT at once, then every wall second
        while True:
            if core.setpoints_received == 0:
                # clock held at its start until the first setpoint: answer commands, say we are here
                now = loop.time()
                if now - last_hb >= 1.0:
                    last_hb = now
                    core.outbox.append((core.heartbeat(), None))
                core.service()
                if core.outbox or self._param_backlog:
                    self._flush()
                await asyncio.sleep(0.005)
                continue
            if self._free_run:
                wall0, k0 = loop.time(), core.k
                while self._free_run:
                    await asyncio.sleep(self.tick)
                    n = k0 + int((loop.time() - wall0) / core.dt) - core.k
                    if n > 0:
                        core.advance(min(n, self.frame_steps))
                    core.service()
                    if core.outbox or self._param_backlog:
                        self._flush()
                continue
            if not self._awaiting:
                self._lockstep_frame()  # start the frames (first setpoint, or back from free-running)
            while not self._free_run:
                late = (self._frame_wall + self.lockstep_timeout - loop.time()) if self._awaiting \
                    else self.lockstep_timeout
                if late > 0:
                    await asyncio.sleep(late)
                    continue
                self.lockstep_timeouts += 1
                self._awaiting = False
                self._free_run = True


_EPOCH_US = 1735689600 * 1_000_000
#: The longest lockstep frame (s): at most this much vehicle time between two answers.
MAX_FRAME_S = 1.0

"""Protocol helpers shared by the offboard node and the fake vehicle."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from .connection import MavlinkConnection

__all__ = ["command_long", "set_message_interval", "wait_heartbeat", "heartbeat_loop", "first_matching"]


def _ack_matches(ack: Any, conn: MavlinkConnection, command: int, target: tuple[int, int]) -> bool:
    if ack.command != command:
        return False
    header = ack._header
    if target[0] and header.srcSystem != target[0]:
        return False
    if target[1] and header.srcComponent != target[1]:
        return False
    # MAVLink 2 extension fields: 0 when the sender leaves them out.
    return ack.target_system in (0, conn.source_system) and ack.target_component in (0, conn.source_component)


async def command_long(
    conn: MavlinkConnection,
    target: tuple[int, int],
    command: int,
    params: Sequence[float] = (),
    *,
    retries: int = 4,
    timeout: float = 0.5,
) -> Any | None:
    """Send COMMAND_LONG and wait for its COMMAND_ACK, resending like MAVSDK.

    The command is sent up to ``retries`` times, ``timeout`` seconds apart,
    with ``confirmation`` counting 0, 1, 2, ...  An ACK matches if it names
    ``command``, comes from ``target`` (0 = any) and is addressed to us or to
    nobody.  A ``MAV_RESULT_IN_PROGRESS`` ACK stops the resending; the wait
    then continues while further progress ACKs arrive at most ``timeout`` apart.

    Parameters
    ----------
    conn : MavlinkConnection
    target : (int, int)
        Target system and component.
    command : int
        A ``MAV_CMD`` value.
    params : sequence of float
        Up to 7 parameters; missing ones are 0.
    retries : int
        Number of transmissions (default 4).
    timeout : float
        Seconds to wait after each transmission (default 0.5).

    Returns
    -------
    COMMAND_ACK or None
        The final ACK; the last IN_PROGRESS ACK if the final one never came;
        None if nothing matching arrived.
    """
    if len(params) > 7:
        raise ValueError("COMMAND_LONG takes at most 7 parameters")
    if retries < 1:
        raise ValueError("retries must be >= 1")
    p = [float(v) for v in params] + [0.0] * (7 - len(params))
    loop = asyncio.get_running_loop()
    acks = conn.subscribe("COMMAND_ACK", maxsize=64)
    progress: Any | None = None
    try:
        for attempt in range(retries):
            conn.send(conn.mav.command_long_encode(target[0], target[1], command, min(attempt, 255), *p))
            deadline = loop.time() + timeout
            while (remaining := deadline - loop.time()) > 0:
                try:
                    ack = await asyncio.wait_for(acks.get(), remaining)
                except TimeoutError:
                    break
                if not _ack_matches(ack, conn, command, target):
                    continue
                if ack.result != mavlink.MAV_RESULT_IN_PROGRESS:
                    return ack
                progress = ack
                deadline = loop.time() + timeout
            if progress is not None:
                return progress
        return None
    finally:
        conn.unsubscribe(acks)


async def set_message_interval(
    conn: MavlinkConnection,
    target: tuple[int, int],
    msg_id: int | str,
    rate_hz: float | None,
    *,
    retries: int = 4,
    timeout: float = 0.5,
) -> Any | None:
    """Ask the vehicle to stream a message at a rate (MAV_CMD_SET_MESSAGE_INTERVAL, 511).

    Parameters
    ----------
    conn : MavlinkConnection
    target : (int, int)
        Target system and component.
    msg_id : int or str
        Message id or name, e.g. ``'ATTITUDE_QUATERNION'``.
    rate_hz : float or None
        Rate in Hz; 0 stops the stream; None restores the default rate.

    Returns
    -------
    COMMAND_ACK or None
        As for `command_long`.
    """
    if isinstance(msg_id, str):
        try:
            msg_id = int(getattr(conn.dialect, f"MAVLINK_MSG_ID_{msg_id}"))
        except AttributeError:
            raise ValueError(f"unknown message type {msg_id!r}") from None
    if rate_hz is None:
        interval_us = 0.0
    elif rate_hz == 0:
        interval_us = -1.0
    elif rate_hz > 0:
        interval_us = 1e6 / rate_hz
    else:
        raise ValueError(f"rate_hz must be >= 0 or None, got {rate_hz}")
    return await command_long(
        conn,
        target,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
        (msg_id, interval_us),
        retries=retries,
        timeout=timeout,
    )


async def wait_heartbeat(
    conn: MavlinkConnection,
    *,
    timeout: float,
    from_system: int | None = None,
    from_component: int | None = None,
) -> Any:
    """Wait for a HEARTBEAT, optionally from a given system and component.

    Parameters
    ----------
    conn : MavlinkConnection
    timeout : float
        Seconds.
    from_system, from_component : int, optional
        Ignore heartbeats from other ids.

    Returns
    -------
    HEARTBEAT

    Raises
    ------
    TimeoutError
    """
    beats = conn.subscribe("HEARTBEAT", maxsize=16)
    try:
        async with asyncio.timeout(timeout):
            while True:
                msg = await beats.get()
                header = msg._header
                if from_system is not None and header.srcSystem != from_system:
                    continue
                if from_component is not None and header.srcComponent != from_component:
                    continue
                return msg
    finally:
        conn.unsubscribe(beats)


async def heartbeat_loop(
    conn: MavlinkConnection,
    *,
    period: float = 1.0,
    mav_type: int = mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    autopilot: int = mavlink.MAV_AUTOPILOT_INVALID,
    base_mode: int = 0,
    custom_mode: int = 0,
    system_status: int = mavlink.MAV_STATE_ACTIVE,
    factory: Callable[[], Any] | None = None,
) -> None:
    """Send a HEARTBEAT every ``period`` seconds until cancelled or the link closes.

    Run it as a task: ``asyncio.create_task(heartbeat_loop(conn))``.  Ticks
    are scheduled on the loop clock, so they do not drift.

    Parameters
    ----------
    conn : MavlinkConnection
    period : float
        Seconds between heartbeats.
    mav_type, autopilot, base_mode, custom_mode, system_status : int
        Fields of a fixed heartbeat (defaults: an onboard controller).
    factory : callable, optional
        ``factory() -> HEARTBEAT`` called at each tick instead, for a
        heartbeat that changes (e.g. the fake vehicle's arming state and mode).
    """
    if period <= 0:
        raise ValueError("period must be > 0")
    loop = asyncio.get_running_loop()
    fixed = conn.mav.heartbeat_encode(mav_type, autopilot, base_mode, custom_mode, system_status)
    next_tick = loop.time()
    while not conn.closed:
        conn.send(factory() if factory is not None else fixed)
        next_tick += period
        now = loop.time()
        if next_tick < now:  # fell behind (suspended loop): skip the missed ticks
            next_tick = now + period
        await asyncio.sleep(next_tick - now)


async def first_matching(items, cond=lambda x: True, timeout: float = 5.0):
    """The first item of an async iterator (a MAVSDK subscription, say) for which ``cond`` holds.

    Raises :class:`asyncio.TimeoutError` when none comes within ``timeout`` s.
    """
    async def run():
        async for x in items:
            if cond(x):
                return x
    return await asyncio.wait_for(run(), timeout)

"""Asyncio MAVLink 2 transport on pymavlink's codec.

Typical use::

    from px4_smc.link import open_connection, wait_heartbeat, set_message_interval

    async with await open_connection("udpin://127.0.0.1:14540", source_system=245,
                                     source_component=190) as conn:
        hb = await wait_heartbeat(conn, timeout=5.0)
        vehicle = (hb.get_srcSystem(), hb.get_srcComponent())
        await set_message_interval(conn, vehicle, "ATTITUDE_QUATERNION", 100.0)
        async for msg in conn:
            ...

See `px4_smc.link.url` for URLs, `px4_smc.link.connection` for the receive and
transmit paths, `px4_smc.link.signing` for MAVLink 2 signing.
"""

from .connection import (
    LinkClosedError,
    LinkStats,
    MavlinkConnection,
    message_is_finite,
    open_connection,
)
from .helpers import command_long, heartbeat_loop, set_message_interval, wait_heartbeat
from .signing import SigningConfig, load_signing_key
from .url import Endpoint, non_loopback_bind, parse_url

__all__ = [
    "Endpoint",
    "LinkClosedError",
    "LinkStats",
    "MavlinkConnection",
    "SigningConfig",
    "command_long",
    "heartbeat_loop",
    "load_signing_key",
    "message_is_finite",
    "non_loopback_bind",
    "open_connection",
    "parse_url",
    "set_message_interval",
    "wait_heartbeat",
]

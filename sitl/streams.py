"""The fake vehicle's telemetry streams: per-link rates, the schedule, SET/GET_MESSAGE_INTERVAL.

Each link has a table of stream intervals (us; -1 off) and the time each stream is next due.
:meth:`StreamScheduler.emit` sends every stream due at a time, building each message once per
time for all links (the builders of :mod:`sitl.telemetry`), in the links' order and each link's
stream order; :attr:`StreamScheduler.next_due` is the earliest time a stream is due, which the
vehicle's stepping checks once per physics step.
"""

from __future__ import annotations

from typing import Any, Callable

__all__ = ["STREAM_RATES_ONBOARD", "STREAM_RATES_GCS", "SENSOR_STREAMS", "LinkStreams", "StreamScheduler",
           "interval_us"]

#: Default stream rates (Hz) of PX4 SITL's onboard link (port 14540), as measured (issue 6).
STREAM_RATES_ONBOARD = {
    "HEARTBEAT": 1.0, "ATTITUDE": 96.0, "ATTITUDE_QUATERNION": 48.0, "HIGHRES_IMU": 48.0,
    "GLOBAL_POSITION_INT": 48.0, "LOCAL_POSITION_NED": 29.0, "ODOMETRY": 29.0, "ALTITUDE": 10.0,
    "ATTITUDE_TARGET": 10.0, "SERVO_OUTPUT_RAW": 10.0, "TIMESYNC": 10.0, "GPS_RAW_INT": 7.5,
    "SYS_STATUS": 5.0, "EXTENDED_SYS_STATE": 5.0, "SCALED_PRESSURE": 5.0, "HOME_POSITION": 0.5,
    "SYSTEM_TIME": 1.0, "DEBUG_VECT": 10.0, "MISSION_CURRENT": 1.0,
}
#: A ground-station link (port 14550), lower rates as PX4's "normal" mode.
STREAM_RATES_GCS = {
    "HEARTBEAT": 1.0, "ATTITUDE": 20.0, "ATTITUDE_QUATERNION": 10.0, "GLOBAL_POSITION_INT": 5.0,
    "LOCAL_POSITION_NED": 5.0, "ALTITUDE": 1.0, "GPS_RAW_INT": 1.0, "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0, "HOME_POSITION": 0.5, "SYSTEM_TIME": 1.0, "TIMESYNC": 1.0,
    "DEBUG_VECT": 1.0, "MISSION_CURRENT": 1.0, "VFR_HUD": 4.0,
}
#: The telemetry that carries the sensors' samples (HIGHRES_IMU: IMU, magnetometer, barometer).
SENSOR_STREAMS = ("HIGHRES_IMU", "SCALED_PRESSURE", "GPS_RAW_INT")


def interval_us(rate_hz: float) -> int:
    """The interval (us) of a rate (Hz); -1 (off) for a rate <= 0."""
    return int(round(1e6 / rate_hz)) if rate_hz > 0 else -1


class LinkStreams:
    """Per-link stream schedule (interval and next due time, us)."""

    def __init__(self, rates: dict[str, float], t_us: int):
        self.defaults = {k: interval_us(v) for k, v in rates.items()}
        self.interval = dict(self.defaults)
        self.next_due = {k: t_us for k in self.interval}


class StreamScheduler:
    """Every link's streams and when they go out.

    Parameters
    ----------
    build : callable
        ``build(name, t_us)`` -> the message (or list of messages) of stream ``name`` at ``t_us``.
    send : callable
        ``send(msg, link_name)``: queue one message on one link.
    """

    def __init__(self, build: Callable[[str, int], Any], send: Callable[[Any, str], None]):
        self._build, self._send = build, send
        self.links: dict[str, LinkStreams] = {}
        self._enabled: list[tuple[str, LinkStreams, list[str]]] = []
        #: The earliest time (us) a stream is due on any link.
        self.next_due = 1 << 62
        #: The shortest interval (us) of an enabled stream on any link (1 << 62 when none is on).
        self.min_interval_us = 1 << 62

    def add_link(self, name: str, rates: dict[str, float], t_us: int) -> None:
        """Register a link with its default stream rates (Hz), every stream due from ``t_us``."""
        self.links[name] = LinkStreams(rates, t_us)
        self.recompute()

    def recompute(self) -> None:
        """Every link's enabled streams (in the links' order) and the earliest time one is due (us).

        Called whenever an interval changes; :meth:`emit` then walks only the enabled streams.
        """
        self._enabled = [(lname, ln, [name for name, iv in ln.interval.items() if iv > 0])
                         for lname, ln in self.links.items()]
        ivs = [ln.interval[name] for _, ln, names in self._enabled for name in names]
        self.min_interval_us = min(ivs) if ivs else 1 << 62
        self._refresh_next_due()

    def _refresh_next_due(self) -> None:
        nd = [ln.next_due[name] for _, ln, names in self._enabled for name in names]
        self.next_due = min(nd) if nd else 1 << 62

    def reads_any(self, names) -> bool:
        """True while a link streams one of ``names``."""
        return any(ln.interval.get(name, 0) > 0 for ln in self.links.values() for name in names)

    def emit(self, t_us: int) -> None:
        """Send every stream due at ``t_us`` and schedule its next time."""
        cache: dict[str, Any] = {}
        send, build = self._send, self._build
        for lname, ln, names in self._enabled:
            next_due, interval = ln.next_due, ln.interval
            for name in names:
                due = next_due[name]
                if t_us < due:
                    continue
                iv = interval[name]
                msg = cache.get(name)
                if msg is None:
                    msg = cache[name] = build(name, t_us)
                if isinstance(msg, list):
                    for m in msg:
                        send(m, lname)
                else:
                    send(msg, lname)
                due += iv
                next_due[name] = due if due > t_us else t_us + iv
        self._refresh_next_due()

    def set_interval(self, name: str, iv: float, link: str | None, t_us: int) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``iv`` us (0 the default, < 0 off) on ``link`` (None: every link).

        The stream is due at ``t_us`` again; intervals below 1 ms (the physics rate) are raised to it.
        """
        ln = self.links.get(link) if link is not None else None
        targets = [ln] if ln is not None else list(self.links.values())
        for ln in targets:
            if iv == 0:
                interval = ln.defaults.get(name, -1)
            elif iv < 0:
                interval = -1
            else:
                interval = max(int(iv), 1000)  # at most 1 kHz, the physics rate
            ln.interval[name] = interval
            ln.next_due[name] = t_us
        self.recompute()

    def interval_on(self, name: str, link: str | None) -> int:
        """MESSAGE_INTERVAL.interval_us of a stream on ``link`` (or the first link): -1 when off."""
        ln = self.links.get(link) or next(iter(self.links.values()))
        return ln.interval.get(name, 0) if ln.interval.get(name, -1) > 0 else -1

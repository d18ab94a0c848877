"""Delay compensation for the offboard node (a Smith-predictor-like state prediction).

The node's telemetry is ``age`` old when it arrives and its setpoint takes about as long again
to reach the vehicle; the outer law sees a state ``age + uplink`` older than the one its command
acts on. With ``NodeConfig.delay_compensation = "auto"`` the node estimates both and predicts
the position and velocity forward over them before the law runs, with the accelerations its
own recent setpoints command (``a = R(q_d) [0, 0, -T/m] + g``, NED), each applied from the
vehicle time it is expected to arrive at. Attitude and rates are held. No law is changed.

Clock offset: TIMESYNC (the node sends ``tc1 = 0, ts1 = its perf_counter_ns``; the vehicle
answers with its own time in ``tc1``). The offset comes from the reply with the smallest round
trip among the recent ones (NTP's minimum filter, error <= half that round trip's asymmetry);
the uplink delay is half the mean recent round trip. Without TIMESYNC replies the offset is
the running minimum of ``arrival - stamp`` (the zero-delay offset, biased by the link's
minimum one-way delay) and the uplink delay is taken equal to the telemetry's age.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..frames import quat_to_rotation

__all__ = ["DELAY_COMPENSATION_MODES", "DelayCompensator"]

DELAY_COMPENSATION_MODES = ("off", "auto")


class DelayCompensator:
    """Round-trip estimate and forward prediction (node wall clock: ``perf_counter_ns``).

    Parameters
    ----------
    mass : float
        kg (the profile's vehicle).
    full_thrust : float
        N at normalised thrust 1.
    gravity : float
        m/s^2.
    max_horizon_s : float
        The prediction horizon is clipped to [0, this].
    window : int
        TIMESYNC replies kept for the offset and round-trip estimates.
    """

    def __init__(self, mass: float, full_thrust: float, gravity: float = 9.81, *, max_horizon_s: float = 0.25,
                 window: int = 30):
        self.mass = float(mass)
        self.full_thrust = float(full_thrust)
        self.gravity = float(gravity)
        self.max_horizon_s = float(max_horizon_s)
        self._sync: deque = deque(maxlen=window)  # (rtt_s, offset_s) offset = node - vehicle
        self._min_arrival_offset: float | None = None
        self._cmds: deque = deque(maxlen=200)  # (wall_s, accel NED (3,))
        self._pending: dict[int, None] = {}
        self.last_horizon_s = 0.0
        self.stats = {"timesync_sent": 0, "timesync_replies": 0}

    # ---------------------------------------------------------------- clock
    def timesync_request(self, now_ns: int) -> int:
        """The ``ts1`` to send (remembered to match its reply)."""
        if len(self._pending) > 64:
            self._pending.clear()
        self._pending[now_ns] = None
        self.stats["timesync_sent"] += 1
        return now_ns

    def on_timesync(self, tc1_ns: int, ts1_ns: int, now_ns: int) -> bool:
        """A TIMESYNC reply (``tc1`` = the vehicle's time of our request ``ts1``); True if it was ours."""
        if tc1_ns <= 0 or ts1_ns not in self._pending:
            return False
        del self._pending[ts1_ns]
        rtt = (now_ns - ts1_ns) * 1e-9
        if not (0.0 <= rtt < 2.0):
            return False
        offset = (ts1_ns + now_ns) * 0.5e-9 - tc1_ns * 1e-9
        self._sync.append((rtt, offset))
        self.stats["timesync_replies"] += 1
        return True

    def clock(self, stamp_s: float, arrival_ns: int) -> tuple[float, float]:
        """(offset node - vehicle, uplink delay) estimates (s), for a sample stamped ``stamp_s``."""
        d = arrival_ns * 1e-9 - stamp_s
        if self._min_arrival_offset is None or d < self._min_arrival_offset:
            self._min_arrival_offset = d
        if self._sync:
            _, offset = min(self._sync)
            up = 0.5 * sum(r for r, _ in self._sync) / len(self._sync)
            return offset, up
        return self._min_arrival_offset, max(0.0, d - self._min_arrival_offset)

    # ----------------------------------------------------------- commands
    def on_command(self, wall_ns: int, q, thrust: float) -> None:
        """A SET_ATTITUDE_TARGET sent at ``wall_ns``: its acceleration (NED, m/s^2) is remembered."""
        f = float(thrust) * self.full_thrust / self.mass
        r = quat_to_rotation(np.asarray(q, dtype=float))
        a = (-f * r[0, 2], -f * r[1, 2], -f * r[2, 2] + self.gravity)
        if all(math.isfinite(v) for v in a):
            self._cmds.append((wall_ns * 1e-9, a))

    # ----------------------------------------------------------- predict
    def predict(self, stamp_s: float, arrival_ns: int, now_ns: int, pos, vel):
        """Position and velocity at the vehicle time the next setpoint is expected to act.

        Returns
        -------
        (tuple, tuple, float)
            Predicted position, velocity (NED) and the horizon used (s).
        """
        offset, up = self.clock(stamp_s, arrival_ns)
        # vehicle time at which the command computed now takes effect
        t_end = now_ns * 1e-9 - offset + up
        h = min(self.max_horizon_s, max(0.0, t_end - stamp_s))
        self.last_horizon_s = h
        if h <= 0.0 or not self._cmds:
            return tuple(pos), tuple(vel), h
        t_end = stamp_s + h
        # command sent at wall w acts from vehicle time w - offset + up; before the first in the window
        # the one sent just before it acts
        px, py, pz = (float(v) for v in pos)
        vx, vy, vz = (float(v) for v in vel)
        cmds = self._cmds
        # find the command in effect at stamp_s
        start_wall = stamp_s + offset - up
        i = len(cmds) - 1
        while i > 0 and cmds[i][0] > start_wall:
            i -= 1
        t = stamp_s
        n = len(cmds)
        while t < t_end:
            a = cmds[i][1]
            t_next = cmds[i + 1][0] - offset + up if i + 1 < n else t_end
            t_next = min(max(t_next, t), t_end)
            dt = t_next - t
            if dt > 0.0:
                px += vx * dt + 0.5 * a[0] * dt * dt
                py += vy * dt + 0.5 * a[1] * dt * dt
                pz += vz * dt + 0.5 * a[2] * dt * dt
                vx += a[0] * dt
                vy += a[1] * dt
                vz += a[2] * dt
            t = t_next
            if i + 1 < n:
                i += 1
            else:
                break
        return (px, py, pz), (vx, vy, vz), h

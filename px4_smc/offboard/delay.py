"""Delay compensation for the offboard node (a Smith-predictor-like state prediction).

The node's telemetry is ``age`` old when it arrives and its setpoint takes about as long again
to reach the vehicle; the outer law sees a state ``age + uplink`` older than the one its command
acts on. With ``NodeConfig.delay_compensation = "auto"`` the node estimates both and predicts
the position and velocity forward over them before the law runs, with the accelerations its
own recent setpoints command (``a = R(q_d) [0, 0, -T/m] + g``, NED), each applied from the
vehicle time it is expected to arrive at. Attitude and rates are held. No law is changed.

The clock (:class:`ClockModel`)
-------------------------------
Vehicle time need not run at the node's rate: lockstep SITL on a loaded machine runs slower
than real time (jMAVSim at 0.7x here), Gazebo or a replay faster; it jumps at a reboot. The
model is ``V(w) = v_ref + rate * (w - w_ref)`` (``w`` node wall time, ``V`` vehicle time), fitted
over the last ``window_s`` of wall time:

* from TIMESYNC (the node sends ``tc1 = 0, ts1 = its perf_counter_ns``; the vehicle answers with
  its own time in ``tc1``): each reply puts the vehicle's time at the round trip's midpoint, within
  half the round trip; the replies within a few ms of the window's smallest round trip (NTP's
  minimum filter) are fitted by least squares, so offset and rate come from the cleanest ones;
* without replies, from the telemetry itself: the stamps are fitted against their arrival times
  and the line is moved up to the freshest sample (the zero-delay envelope: an offset biased by
  the link's smallest one-way delay, with the same rate).

Trust: no prediction until the fit spans ``min_span_s`` of wall time with ``min_points``; a reply
off the fitted line by more than ``jump_tol_s`` (plus its round trip) restarts the window (a clock
jump, a reboot) and the prediction stays off until the fit is trustworthy again. The horizon is
bounded by what the link can have: the window's largest round trip (in vehicle time) plus two
telemetry periods (PX4 stamps a sample before its stream sends it); a window whose round trips put that
bound beyond ``max_horizon_s`` turns the prediction off (a starved machine's TIMESYNC round trips of
0.3-0.6 s on loopback: a clipped horizon predicts a state that is neither). A horizon that the fit puts
beyond that bound for ``untrust_after`` samples in a row means the clock model is wrong: the
window is restarted and the prediction is off until it is rebuilt. Each change of trust is an
event (:attr:`DelayCompensator.events`) the node logs.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..frames import quat_to_rotation

__all__ = ["DELAY_COMPENSATION_MODES", "ClockModel", "DelayCompensator"]

DELAY_COMPENSATION_MODES = ("off", "auto")
#: MAVLink's ``time_boot_ms`` is a uint32 of milliseconds: it wraps every 2^32 ms (49.7 days). PX4's
#: lockstep SITL with jMAVSim counts from the Unix epoch, so its telemetry stamps are the TIMESYNC
#: clock modulo this (s).
TIME_BOOT_WRAP_S = 2**32 * 1e-3


class ClockModel:
    """Vehicle time as a linear function of node wall time, fitted on a sliding window.

    Parameters
    ----------
    window_s : float
        Wall time over which points are kept (s).
    min_span_s : float
        The fit is trusted once its points span this much wall time (s).
    min_points : int
        ... and at least this many of them.
    jump_tol_s : float
        A TIMESYNC reply further than this (plus half its round trip) from the fit restarts
        the window (s of vehicle time).
    rate_bounds : (float, float)
        Plausible vehicle-to-wall rates; a fit outside them is not trusted.
    """

    def __init__(self, *, window_s: float = 10.0, min_span_s: float = 1.0, min_points: int = 5,
                 jump_tol_s: float = 0.05, rate_bounds: tuple[float, float] = (0.05, 50.0)):
        self.window_s = float(window_s)
        self.min_span_s = float(min_span_s)
        self.min_points = int(min_points)
        self.jump_tol_s = float(jump_tol_s)
        self.rate_bounds = rate_bounds
        self._sync: deque = deque()  # (w_mid, v, rtt) in s
        self._tel: deque = deque()  # (w_arrival, stamp) in s
        self._fit: tuple[float, float, float] | None = None  # (w_ref, v_ref, rate)
        self._fit_from = ""
        self._tel_fit_at = -math.inf
        self.resets = 0
        self.last_reset_reason = ""

    # ----------------------------------------------------------- samples
    def add_timesync(self, w_mid: float, v: float, rtt: float) -> bool:
        """One TIMESYNC reply: the vehicle was at ``v`` at wall ``w_mid`` (within ``rtt / 2``).

        Returns False when the reply disagreed with the fit and the window was restarted.
        """
        ok = True
        if self._fit_from == "timesync" and self.trusted()[0]:  # before that the rate is not known yet
            resid = v - self.vehicle_time(w_mid)
            if abs(resid) > self.jump_tol_s + 0.5 * rtt:
                self.reset(f"vehicle clock jumped by {resid:+.3f} s")
                ok = False
        self._sync.append((w_mid, v, rtt))
        self._trim(self._sync, w_mid)
        self._refit_sync()
        return ok

    def add_telemetry(self, w_arrival: float, stamp: float) -> None:
        """A telemetry sample stamped ``stamp`` (vehicle s) that arrived at wall ``w_arrival``."""
        tel = self._tel
        if tel and stamp < tel[-1][1] - self.jump_tol_s:
            tel.clear()  # the vehicle's clock went back: a reboot
        tel.append((w_arrival, stamp))
        self._trim(tel, w_arrival)
        if not self._sync and w_arrival - self._tel_fit_at >= 0.1:
            self._refit_telemetry()
            self._tel_fit_at = w_arrival

    def reset(self, why: str) -> None:
        """Forget every point (the model is rebuilt from the next ones)."""
        self._sync.clear()
        self._tel.clear()
        self._fit = None
        self._fit_from = ""
        self._tel_fit_at = -math.inf
        self.resets += 1
        self.last_reset_reason = why

    def _trim(self, dq: deque, w_now: float) -> None:
        while dq and dq[0][0] < w_now - self.window_s:
            dq.popleft()

    # ----------------------------------------------------------- fits
    def _refit_sync(self) -> None:
        pts = self._sync
        if not pts:
            self._fit = None
            return
        rtt_min = min(p[2] for p in pts)
        sel = [p for p in pts if p[2] <= rtt_min + max(0.002, 0.5 * rtt_min)]
        self._fit = _line(sel)
        self._fit_from = "timesync"

    def _refit_telemetry(self) -> None:
        pts = self._tel
        if len(pts) < 2:
            self._fit = None
            return
        w = np.fromiter((p[0] for p in pts), float, len(pts))
        v = np.fromiter((p[1] for p in pts), float, len(pts))
        w_ref = float(w[-1])
        dw = w - w_ref
        span = float(dw[-1] - dw[0])
        rate = float(np.polyfit(dw, v, 1)[0]) if span > 0 else 1.0
        v_ref = float(np.max(v - rate * dw))  # the freshest sample as if it had no age
        self._fit = (w_ref, v_ref, rate)
        self._fit_from = "telemetry"

    # ----------------------------------------------------------- answers
    @property
    def source(self) -> str:
        """``timesync``, ``telemetry`` or ``""`` (no fit)."""
        return self._fit_from if self._fit is not None else ""

    @property
    def rate(self) -> float:
        """Vehicle seconds per wall second (1.0 before any fit)."""
        return self._fit[2] if self._fit is not None else 1.0

    def vehicle_time(self, w: float) -> float:
        """The vehicle's time at node wall time ``w`` (s); NaN before any fit."""
        if self._fit is None:
            return math.nan
        w_ref, v_ref, rate = self._fit
        return v_ref + rate * (w - w_ref)

    def span_s(self) -> float:
        pts = self._sync if self._fit_from == "timesync" else self._tel
        return pts[-1][0] - pts[0][0] if len(pts) >= 2 else 0.0

    def trusted(self) -> tuple[bool, str]:
        """Whether the fit can be used, and why not."""
        if self._fit is None:
            return False, "no clock samples"
        pts = self._sync if self._fit_from == "timesync" else self._tel
        if len(pts) < self.min_points or self.span_s() < self.min_span_s:
            return False, f"clock fit spans {self.span_s():.2f} s with {len(pts)} points"
        lo, hi = self.rate_bounds
        if not lo <= self.rate <= hi:
            return False, f"clock rate {self.rate:.3f} outside [{lo:g}, {hi:g}]"
        return True, ""

    def round_trip(self) -> tuple[float, float]:
        """(mean, largest) TIMESYNC round trip in the window (wall s); (nan, nan) without replies."""
        if not self._sync:
            return math.nan, math.nan
        r = [p[2] for p in self._sync]
        return sum(r) / len(r), max(r)


def _line(pts) -> tuple[float, float, float]:
    """Least-squares ``v = v_ref + rate (w - w_ref)`` through (w, v, ...) points; rate 1 with one point."""
    w_ref = pts[-1][0]
    if len(pts) == 1 or pts[-1][0] - pts[0][0] <= 0.0:
        w0, v0 = pts[-1][0], pts[-1][1]
        return (w0, v0, 1.0)
    n = len(pts)
    mw = sum(p[0] - w_ref for p in pts) / n
    mv = sum(p[1] for p in pts) / n
    sww = sum((p[0] - w_ref - mw) ** 2 for p in pts)
    swv = sum((p[0] - w_ref - mw) * (p[1] - mv) for p in pts)
    rate = swv / sww if sww > 0 else 1.0
    return (w_ref, mv - rate * mw, rate)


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
        The prediction horizon is never longer than this (s of vehicle time).
    sample_period_s : float
        The telemetry's period (s): a sample may wait up to about one period in the vehicle
        before its stream sends it, so the horizon's bound allows two.
    untrust_after : int
        Consecutive samples whose horizon exceeds what the link can have before the clock
        model is declared wrong and rebuilt.
    clock : ClockModel or None
        The vehicle clock model (a default one when None).
    """

    def __init__(self, mass: float, full_thrust: float, gravity: float = 9.81, *, max_horizon_s: float = 0.25,
                 sample_period_s: float = 0.01, untrust_after: int = 20, clock: ClockModel | None = None):
        self.mass = float(mass)
        self.full_thrust = float(full_thrust)
        self.gravity = float(gravity)
        self.max_horizon_s = float(max_horizon_s)
        self.sample_period_s = float(sample_period_s)
        self.untrust_after = int(untrust_after)
        self.clock_model = clock if clock is not None else ClockModel()
        self._cmds: deque = deque(maxlen=200)  # (wall_s, accel NED (3,))
        self._pending: dict[int, None] = {}
        self._excess = 0
        self._trusted = False
        self._wrap_shift = 0.0
        self.last_horizon_s = 0.0
        self.events: list[str] = []
        self.stats = {"timesync_sent": 0, "timesync_replies": 0, "clock_resets": 0, "untrusted_steps": 0,
                      "horizon_clipped": 0}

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
        if not self.clock_model.add_timesync((ts1_ns + now_ns) * 0.5e-9, tc1_ns * 1e-9, rtt):
            self._note_reset()
        self.stats["timesync_replies"] += 1
        return True

    def _note_reset(self) -> None:
        self.stats["clock_resets"] += 1
        self._excess = 0
        if self._trusted:
            self._trusted = False
            self.events.append(f"delay compensation off: {self.clock_model.last_reset_reason}")

    def _uplink_wall(self) -> float:
        mean_rtt, _ = self.clock_model.round_trip()
        return 0.5 * mean_rtt if math.isfinite(mean_rtt) else 0.0

    def horizon_bound(self) -> float:
        """The longest horizon the link can have (s of vehicle time)."""
        _, rtt_max = self.clock_model.round_trip()
        if not math.isfinite(rtt_max):
            return self.max_horizon_s
        return min(self.max_horizon_s, self.clock_model.rate * rtt_max + 2.0 * self.sample_period_s)

    # ----------------------------------------------------------- commands
    def on_command(self, wall_ns: int, q, thrust: float) -> None:
        """A SET_ATTITUDE_TARGET sent at ``wall_ns``: its acceleration (NED, m/s^2) is remembered."""
        f = float(thrust) * self.full_thrust / self.mass
        r = quat_to_rotation(np.asarray(q, dtype=float))
        a = (-f * r[0, 2], -f * r[1, 2], -f * r[2, 2] + self.gravity)
        if all(math.isfinite(v) for v in a):
            self._cmds.append((wall_ns * 1e-9, a))

    def forget_commands(self) -> None:
        """Drop the remembered setpoints (the law resumes after others flew: theirs are not known)."""
        self._cmds.clear()

    # ----------------------------------------------------------- predict
    def horizon(self, stamp_s: float, arrival_ns: int, now_ns: int) -> float:
        """The prediction horizon for a sample (s of vehicle time); 0 while the clock is not trusted."""
        cm = self.clock_model
        cm.add_telemetry(arrival_ns * 1e-9, stamp_s)
        ok, why = cm.trusted()
        _, rtt_max = cm.round_trip()
        if ok and math.isfinite(rtt_max) and cm.rate * rtt_max + 2.0 * self.sample_period_s > self.max_horizon_s:
            # a link slower than the prediction may cover: a clipped horizon would predict a state that is
            # neither the one the command acts on nor the one measured (on jMAVSim with its CPU starved,
            # round trips of 0.3-0.6 s on loopback and the vehicle swinging by metres)
            ok, why = False, (f"round trip {rtt_max * 1e3:.0f} ms in the window, beyond the "
                              f"{self.max_horizon_s:.3f} s the prediction covers")
            self._excess = 0
        if not ok:
            if self._trusted:
                self.events.append(f"delay compensation off: {why}")
            self._trusted = False
            self.stats["untrusted_steps"] += 1
            return 0.0
        if not self._trusted:
            mean_rtt, _ = cm.round_trip()
            rtt = f", round trip {mean_rtt * 1e3:.1f} ms" if math.isfinite(mean_rtt) else ""
            self.events.append(f"delay compensation on: vehicle clock rate {cm.rate:.4f} from {cm.source}{rtt}")
            self._trusted = True
        h_raw = cm.vehicle_time(now_ns * 1e-9 + self._uplink_wall()) - stamp_s
        self._wrap_shift = -TIME_BOOT_WRAP_S * round(h_raw / TIME_BOOT_WRAP_S)  # time_boot_ms wrapped
        h_raw += self._wrap_shift
        bound = self.horizon_bound()
        if h_raw > bound:
            self._excess += 1
            self.stats["horizon_clipped"] += 1
            if self._excess >= self.untrust_after:
                cm.reset(f"horizon {h_raw:.3f} s for {self._excess} samples, beyond the link's {bound:.3f} s")
                self._note_reset()
                return 0.0
        else:
            self._excess = 0
        return min(bound, max(0.0, h_raw))

    def predict(self, stamp_s: float, arrival_ns: int, now_ns: int, pos, vel):
        """Position and velocity at the vehicle time the next setpoint is expected to act.

        Returns
        -------
        (tuple, tuple, float)
            Predicted position, velocity (NED) and the horizon used (s).
        """
        h = self.horizon(stamp_s, arrival_ns, now_ns)
        self.last_horizon_s = h
        if h <= 0.0 or not self._cmds:
            return tuple(pos), tuple(vel), h
        cm = self.clock_model
        up = self._uplink_wall()
        t_end = stamp_s + h
        px, py, pz = (float(v) for v in pos)
        vx, vy, vz = (float(v) for v in vel)
        cmds = self._cmds
        n = len(cmds)

        shift = self._wrap_shift

        def acts_at(k: int) -> float:  # vehicle time command k takes effect, on the telemetry's time base
            return cm.vehicle_time(cmds[k][0] + up) + shift

        # the command in effect at stamp_s: the last one acting at or before it (else the first)
        i = n - 1
        while i > 0 and acts_at(i) > stamp_s:
            i -= 1
        t = stamp_s
        while t < t_end:
            a = cmds[i][1]
            t_next = acts_at(i + 1) if i + 1 < n else t_end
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

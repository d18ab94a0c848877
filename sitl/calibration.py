"""Replay PX4's logged attitude setpoints through the fake vehicle and compare the step responses.

The inner-loop identification flights of ``../shared/px4-sitl-flights/`` (``sysid_*_px4.ulg``)
hold PX4's ``vehicle_attitude_setpoint`` (q_d, thrust_body) and its ``vehicle_attitude``.
:func:`replay` feeds the logged setpoints, open loop, to a :class:`~sitl.core.VehicleCore`
flying a PX4 airframe (``VehicleCore(airframe=...)``) as SET_ATTITUDE_TARGET at their logged
times; :func:`step_responses` measures both sides the same way (10-90 % rise, overshoot, 5 %
settling from the step; :func:`px4_smc.metrics.step_info`).

The step times: PX4 logs vehicle_attitude_setpoint at 20 Hz and vehicle_rates_setpoint at
50 Hz (the client sent at 50 Hz), so a logged sample is up to 50 ms younger than the change it
carries. A step's time is taken as the middle of the interval both topics bound it to (after
the last sample of either with the old value, at or before the first with the new one); the
replay applies the step then and both sides measure from it.

The replay starts at rest 1 km up (no ground within reach of the open-loop thrust) in the
attitude PX4 had, holds the first logged setpoint for ``lead`` seconds, then plays the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from px4_smc.frames import quats_to_euler
from px4_smc.metrics import step_info

__all__ = ["LoggedFlight", "read_sysid_log", "replay", "step_responses", "STEPS"]

#: The identification sequence's first step on each axis: (label, axis, size in deg).
STEPS = (("roll +10", 0, 10.0), ("pitch +10", 1, 10.0), ("roll +20", 0, 20.0), ("yaw +90", 2, 90.0))
_TOPICS = ["vehicle_attitude_setpoint", "vehicle_attitude", "vehicle_rates_setpoint"]


@dataclass
class LoggedFlight:
    """What the replay and the comparison need from a PX4 log (times in s since the log start)."""

    t_sp: np.ndarray  # (n,) setpoint times, steps moved to their estimated time
    q_sp: np.ndarray  # (n, 4) q_d (w, x, y, z)
    thrust: np.ndarray  # (n,) collective thrust, -thrust_body z
    t_att: np.ndarray  # (m,) PX4's attitude
    euler_att: np.ndarray  # (3, m) deg
    steps: list  # (axis, t0, before deg, after deg, t_end)


def _euler_deg(q: np.ndarray) -> np.ndarray:
    return np.degrees(np.stack(quats_to_euler(q)))


def read_sysid_log(path) -> LoggedFlight:
    """PX4's setpoints and attitude from a ``sysid_*_px4.ulg``, with the step times estimated."""
    from pyulog import ULog

    u = ULog(str(path), _TOPICS)
    d = {ds.name: ds.data for ds in u.data_list if ds.multi_id == 0}
    t0 = u.start_timestamp
    sp, att, rs = d["vehicle_attitude_setpoint"], d["vehicle_attitude"], d["vehicle_rates_setpoint"]
    t_sp = (sp["timestamp"].astype(np.int64) - t0) * 1e-6
    q_sp = np.stack([sp[f"q_d[{i}]"] for i in range(4)], 1).astype(float)
    thrust = -sp["thrust_body[2]"].astype(float)
    t_att = (att["timestamp_sample"].astype(np.int64) - t0) * 1e-6
    e_att = _euler_deg(np.stack([att[f"q[{i}]"] for i in range(4)], 1).astype(float))
    t_rs = (rs["timestamp"].astype(np.int64) - t0) * 1e-6
    rates = (rs["roll"], rs["pitch"], rs["yaw"])
    e_sp = _euler_deg(q_sp)
    events = []
    for ax in range(3):
        for j in np.where(np.abs(np.diff(e_sp[ax])) > 3.0)[0]:
            events.append((j + 1, ax))
    events.sort()
    steps = []
    t_sp = t_sp.copy()
    for j, ax in events:
        lo, hi = t_sp[j - 1], t_sp[j]
        # the rate setpoint's jump bounds it too (its sign follows the step's)
        amp = math.radians(e_sp[ax][j] - e_sp[ax][j - 1])
        r = np.asarray(rates[ax], dtype=float)
        k = np.where((t_rs > lo) & (t_rs <= hi + 0.05) & (np.sign(amp) * r > 0.5 * abs(amp)))[0]
        if len(k):
            hi = min(hi, t_rs[k[0]])
            if k[0] > 0:
                lo = max(lo, t_rs[k[0] - 1])
        t_sp[j] = 0.5 * (lo + hi) if hi > lo else hi
    for n, (j, ax) in enumerate(events):
        t_end = t_sp[events[n + 1][0]] if n + 1 < len(events) else t_sp[j] + 5.0
        steps.append((ax, float(t_sp[j]), float(e_sp[ax][j - 1]), float(e_sp[ax][j]), float(t_end)))
    return LoggedFlight(t_sp, q_sp, thrust, t_att, e_att, steps)


def replay(airframe, flight: LoggedFlight, t_start: float, t_end: float, *, lead: float = 1.0,
           physics: str = "compiled", cfg=None) -> tuple[np.ndarray, np.ndarray]:
    """Fly the logged setpoints in [t_start, t_end] on the fake vehicle -> (t, euler deg (3, n)) at 250 Hz."""
    from pymavlink.dialects.v20 import common as M

    from px4_smc.model.dynamics import initial_state

    from .core import VehicleCore

    core = VehicleCore(cfg, airframe=airframe, physics=physics)
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    dec = M.MAVLink(None)

    def send(msg):
        core.handle(dec.decode(bytearray(msg.pack(mav))), "onboard")

    i0 = int(np.searchsorted(flight.t_sp, t_start))
    e0 = np.radians([np.interp(t_start, flight.t_att, flight.euler_att[k]) for k in range(3)])
    s = initial_state((0.0, 0.0, -1000.0))
    s[6:9] = e0
    core.state = s
    core.estimator.step(core.t, s, s, core.motors, (core.wind, core.force_dist, core.torque_dist))

    def setpoint(i):
        send(mav.set_attitude_target_encode(core.time_boot_ms, 1, 1, 7, [float(c) for c in flight.q_sp[i]],
                                            0.0, 0.0, 0.0, float(min(1.0, max(0.0, flight.thrust[i])))))

    setpoint(i0)
    for cmd, p in ((176, (1, 6)), (400, (1,))):
        pp = list(p) + [0.0] * (7 - len(p))
        send(mav.command_long_encode(1, 1, cmd, 0, *pp))
    core.outbox.clear()
    if not (core.armed and core.mode == "OFFBOARD"):
        raise RuntimeError("the fake vehicle did not arm in OFFBOARD")
    n_lead = int(round(lead / core.dt))
    for _ in range(n_lead // 20):
        setpoint(i0)
        core.advance(20)
        core.outbox.clear()
    # play: time since t_start -> core steps after the lead
    k_base = core.k
    ts, eu = [], []
    i = i0
    n = int(round((t_end - t_start) / core.dt))
    step = 4  # record at the control rate (250 Hz)
    for k in range(0, n, step):
        t_log = t_start + k * core.dt
        while i + 1 < len(flight.t_sp) and flight.t_sp[i + 1] <= t_log + 1e-9:
            i += 1
            setpoint(i)
        core.advance(step)
        core.outbox.clear()
        ts.append(t_start + (core.k - k_base) * core.dt)
        eu.append(core.state[6:9].copy())
    core.close()
    e = np.degrees(np.array(eu).T)
    e[2] = np.degrees(np.unwrap(np.radians(e[2])))
    return np.array(ts), e


def step_responses(flight: LoggedFlight, t: np.ndarray, euler: np.ndarray, band: float = 0.05) -> dict:
    """{label: (rise s, overshoot %, settling s)} of the :data:`STEPS` in an attitude record."""
    out = {}
    for label, axis, size in STEPS:
        for ax, t0, before, after, t_end in flight.steps:
            if ax == axis and abs(before) < 1.0 and abs(after - size) < 1.0:
                m = (t >= t0 - 0.1) & (t < t_end)
                si = step_info(t[m], euler[ax][m], y_final=after, t_step=t0, settling_band=band)
                out[label] = (si.rise_time, si.overshoot, si.settling_time)
                break
    return out

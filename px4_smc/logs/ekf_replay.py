"""The project's EKF on a PX4 log's own sensors, beside EKF2's estimate and the simulator's ground truth.

A PX4 SITL log holds the sensor samples EKF2 fused (``sensor_combined`` at the IMU rate,
``vehicle_gps_position``, ``vehicle_magnetometer``, ``vehicle_air_data``), EKF2's output
(``vehicle_local_position``, ``vehicle_attitude``) and the simulator's truth
(``vehicle_local_position_groundtruth``, ``vehicle_attitude_groundtruth``,
``vehicle_global_position_groundtruth``). :func:`replay_estimator` feeds the samples, in time order, to
:class:`~px4_smc.estimation.estimator.Estimator` with a PX4 simulator's sensor figures
(``configs/px4_sensors/``), and through the output stage the fake vehicle reports (EKF2's output predictor,
:class:`~px4_smc.estimation.chain.Ekf2Output`, when the figures ask for it), so the two filters are compared
on the very same data, without the closed loop: what the fake vehicle's estimate does differently from PX4's is then either the filter
(this comparison) or the sensors and the flight (not this one). ``scripts/px4_ekf_replay.py`` prints
:func:`compare_estimates`.

The replay is open loop and needs no model of the vehicle; the home position is the truth's first
global fix and the magnetic field the mean, over the first seconds, of the magnetometer rotated to
NED by the true attitude (what SIH's world magnetic model gave it).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..estimation.chain import Ekf2Output
from ..estimation.estimator import Estimator
from ..estimation.params import EstimatorParams
from ..frames import quat_to_dcm, quat_to_euler
from ..model.sensors import BaroSample, GpsSample, ImuSample, MagSample
from ..params import HomeParams, MagneticField
from .reader import ULog

__all__ = ["TOPICS", "BANDS_HZ", "Replay", "replay_estimator", "band_std", "compare_estimates"]

#: The topics a replay reads.
TOPICS = ("sensor_combined", "vehicle_gps_position", "vehicle_magnetometer", "vehicle_air_data",
          "vehicle_local_position", "vehicle_attitude", "vehicle_local_position_groundtruth",
          "vehicle_attitude_groundtruth", "vehicle_global_position_groundtruth")
#: Frequency bands (Hz) the velocity error is split into.
BANDS_HZ = ((0.0, 0.1), (0.1, 0.3), (0.3, 1.0), (1.0, 3.0))
#: s of the start over which the field is averaged (the vehicle at rest on the ground).
FIELD_SECONDS = 3.0
_G = 9.80665  # PX4's CONSTANTS_ONE_G


@dataclass(frozen=True)
class Replay:
    """Three estimates of one flight on the log's clock (s from the first IMU sample).

    ``*_t`` are times (s), ``*_p`` NED positions (m, each in its own local frame), ``*_v`` NED
    velocities (m/s), ``*_euler`` roll, pitch, yaw (rad); ``ours`` is the project's EKF, ``ekf2``
    PX4's, ``truth`` the simulator's.
    """

    ours_t: np.ndarray
    ours_p: np.ndarray
    ours_v: np.ndarray
    ours_euler: np.ndarray
    ekf2_t: np.ndarray
    ekf2_p: np.ndarray
    ekf2_v: np.ndarray
    ekf2_att_t: np.ndarray
    ekf2_euler: np.ndarray
    truth_t: np.ndarray
    truth_p: np.ndarray
    truth_v: np.ndarray
    truth_att_t: np.ndarray
    truth_euler: np.ndarray
    armed: tuple[float, float]  # (first, last) time the vehicle was armed (s), or the log's span
    field_ned: tuple[float, float, float]  # the field the magnetometer was compared with (Gauss, NED)
    home: tuple[float, float, float]  # latitude, longitude (deg), altitude AMSL (m) of the NED origin


def _topics(path: str | Path) -> dict:
    u = ULog(str(path), list(TOPICS) + ["actuator_armed"])
    d = {x.name: x.data for x in u.data_list if x.multi_id == 0}
    missing = [t for t in TOPICS if t not in d]
    if missing:
        raise ValueError(f"no {', '.join(missing)} in the log (a PX4 SITL log with ground truth is needed)")
    gps = d["vehicle_gps_position"]
    if "latitude_deg" not in gps:
        raise ValueError("vehicle_gps_position has no latitude_deg (a PX4 log of 2024 or later is needed)")
    return d


def _quats(d: dict) -> np.ndarray:
    return np.stack([np.asarray(d[f"q[{j}]"], dtype=float) for j in range(4)], axis=1)


def _euler(q: np.ndarray) -> np.ndarray:
    return np.array([quat_to_euler(tuple(r)) for r in q])


def replay_estimator(path: str | Path, sensors, overrides: dict | None = None) -> Replay:
    """Run the project's EKF over a PX4 log's sensor samples.

    Parameters
    ----------
    path : str or Path
        A PX4 SITL ``.ulg`` with the :data:`TOPICS`.
    sensors : SensorParams
        The simulator's sensor figures (``load_px4_sensors(name)[0]``); the estimator's noise figures
        follow from them (:meth:`EstimatorParams.from_sensors`) with ``overrides`` applied.
    overrides : dict, optional
        :class:`~px4_smc.estimation.params.EstimatorParams` fields (``load_px4_sensors(name)[1]``).

    Returns
    -------
    Replay
    """
    d = _topics(path)
    sc, gps, mag, air = (d[k] for k in ("sensor_combined", "vehicle_gps_position", "vehicle_magnetometer",
                                        "vehicle_air_data"))
    t0 = int(sc["timestamp"][0])

    def clock(us):
        return (np.asarray(us, dtype=np.int64) - t0) / 1e6

    att_g, glob_g, loc_g = (d[k] for k in ("vehicle_attitude_groundtruth", "vehicle_global_position_groundtruth",
                                          "vehicle_local_position_groundtruth"))
    tq = clock(att_g["timestamp"])
    q_true = _quats(att_g)
    t_mag = clock(mag["timestamp_sample"])
    m_body = np.stack([np.asarray(mag[f"magnetometer_ga[{j}]"], dtype=float) for j in range(3)], axis=1)
    start = np.flatnonzero(t_mag < t_mag[0] + FIELD_SECONDS)
    k = np.clip(np.searchsorted(tq, t_mag[start]), 0, len(tq) - 1)
    field_ned = np.mean([np.reshape(quat_to_dcm(tuple(q_true[j])), (3, 3)) @ m_body[i] for i, j in zip(start, k)],
                        axis=0)
    field = MagneticField(north=float(field_ned[0]), east=float(field_ned[1]), down=float(field_ned[2]),
                          inclination=0.0, declination=0.0, horizontal_intensity=0.0,
                          total_intensity=float(np.linalg.norm(field_ned)))
    home = HomeParams(lat=float(glob_g["lat"][0]), lon=float(glob_g["lon"][0]), alt=float(glob_g["alt"][0]),
                      init_north=0.0, init_east=0.0, init_down=0.0, gravity=_G)
    params = EstimatorParams.from_sensors(sensors, **(overrides or {}))
    est = Estimator(sensors, field, home, params)
    # the output stage the fake vehicle reports through (EstimationChain): EKF2's output predictor
    out_stage = Ekf2Output(params.output_tau_vel, params.output_tau_pos, _G) if params.output_tau_vel > 0.0 else None

    # every sample with its time and a rank that puts, at one instant, the aiding samples before the IMU
    # (the order SensorSuite.update returns them in)
    events: list[tuple[float, int, object]] = []
    ti = clock(sc["timestamp"])
    acc = np.stack([np.asarray(sc[f"accelerometer_m_s2[{j}]"], dtype=float) for j in range(3)], axis=1)
    gyr = np.stack([np.asarray(sc[f"gyro_rad[{j}]"], dtype=float) for j in range(3)], axis=1)
    events += [(float(t), 3, ImuSample(float(t), tuple(a), tuple(w)))
               for t, a, w in zip(ti, acc.tolist(), gyr.tolist())]
    tg = clock(gps["timestamp_sample"])
    for i, t in enumerate(tg):
        vel = (float(gps["vel_n_m_s"][i]), float(gps["vel_e_m_s"][i]), float(gps["vel_d_m_s"][i]))
        events.append((float(t), 0, GpsSample(float(t), float(t), float(gps["latitude_deg"][i]),
                                              float(gps["longitude_deg"][i]), float(gps["altitude_msl_m"][i]), vel)))
    events += [(float(t), 2, MagSample(float(t), tuple(m))) for t, m in zip(t_mag, m_body.tolist())]
    tb = clock(air["timestamp_sample"])
    alt = np.asarray(air["baro_alt_meter"], dtype=float)
    events += [(float(t), 1, BaroSample(float(t), float(a - alt[0]), 0.0, 0.0)) for t, a in zip(tb, alt)]
    events.sort(key=lambda e: (e[0], e[1]))

    out = []
    for t, kind, sample in events:
        est.update(sample)
        if kind == 3 and est.initialised:
            e = est.estimate(t)
            if out_stage is not None:
                out_stage.imu(sample, est.quaternion, est.biases[1], e)
                out.append((t, *out_stage.p, *out_stage.v, *e.euler))
            else:
                out.append((t, *e.position, *e.velocity, *e.euler))
    if not out:
        raise ValueError("the estimator never started (no magnetometer sample before an IMU sample)")
    o = np.array(out)

    lp, att = d["vehicle_local_position"], d["vehicle_attitude"]
    xyz = ("x", "y", "z")
    vxyz = ("vx", "vy", "vz")
    armed = (float(ti[0]), float(ti[-1]))
    arm = d.get("actuator_armed")
    if arm is not None and np.any(arm["armed"]):
        on = np.flatnonzero(arm["armed"])
        ta = clock(arm["timestamp"])
        armed = (float(ta[on[0]]), float(ta[on[-1] + 1]) if on[-1] + 1 < len(ta) else float(ti[-1]))
    return Replay(
        ours_t=o[:, 0], ours_p=o[:, 1:4], ours_v=o[:, 4:7], ours_euler=o[:, 7:10],
        ekf2_t=clock(lp["timestamp_sample"] if "timestamp_sample" in lp else lp["timestamp"]),
        ekf2_p=np.stack([np.asarray(lp[c], dtype=float) for c in xyz], axis=1),
        ekf2_v=np.stack([np.asarray(lp[c], dtype=float) for c in vxyz], axis=1),
        ekf2_att_t=clock(att["timestamp_sample"] if "timestamp_sample" in att else att["timestamp"]),
        ekf2_euler=_euler(_quats(att)),
        truth_t=clock(loc_g["timestamp_sample"] if "timestamp_sample" in loc_g else loc_g["timestamp"]),
        truth_p=np.stack([np.asarray(loc_g[c], dtype=float) for c in xyz], axis=1),
        truth_v=np.stack([np.asarray(loc_g[c], dtype=float) for c in vxyz], axis=1),
        truth_att_t=tq, truth_euler=_euler(q_true), armed=armed,
        field_ned=tuple(float(c) for c in field_ned), home=(home.lat, home.lon, home.alt))


def band_std(x: np.ndarray, rate_hz: float, bands=BANDS_HZ) -> list[float]:
    """Standard deviation of ``x`` (uniformly sampled at ``rate_hz``) in each frequency band, from its
    Hann-windowed spectrum (the shares of the window's power, times the series' std)."""
    y = np.asarray(x, dtype=float) - np.mean(x)
    p = np.abs(np.fft.rfft(y * np.hanning(len(y)))) ** 2
    f = np.fft.rfftfreq(len(y), 1.0 / rate_hz)
    total = p.sum()
    return [float(np.std(y) * np.sqrt(p[(f >= lo) & (f < hi)].sum() / total)) if total > 0 else 0.0
            for lo, hi in bands]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def compare_estimates(r: Replay, t_from: float | None = None, t_to: float | None = None,
                      rate_hz: float = 50.0) -> dict:
    """The two filters' errors against the truth over ``[t_from, t_to]`` (default: the armed span less
    its first and last 5 s), on a uniform ``rate_hz`` grid.

    Returns
    -------
    dict
        ``{"window_s": (t0, t1), "ekf2" | "ours": {"vel_rms": [N, E, D] (m/s), "vel_bands": [[per band]
        x N, E, D] (m/s), "pos_wander": [N, E, D] (m, the error's std: each filter's frame offset
        removed), "att_rms_deg": [roll, pitch, yaw]}}``
    """
    t0 = r.armed[0] + 5.0 if t_from is None else t_from
    t1 = r.armed[1] - 5.0 if t_to is None else t_to
    lo = max(t0, r.ours_t[0], r.ekf2_t[0], r.truth_t[0])
    hi = min(t1, r.ours_t[-1], r.ekf2_t[-1], r.truth_t[-1])
    if not hi - lo > 10.0 / rate_hz:
        raise ValueError(f"the window [{t0:g}, {t1:g}] s holds no common span of the three estimates")
    g = np.arange(lo, hi, 1.0 / rate_hz)

    def on(t, a):
        return np.stack([np.interp(g, t, a[:, j]) for j in range(a.shape[1])], axis=1)

    tv, tp = on(r.truth_t, r.truth_v), on(r.truth_t, r.truth_p)
    te = on(r.truth_att_t, r.truth_euler)
    res: dict = {"window_s": (float(lo), float(hi))}
    for name, (t, p, v, ta, eu) in {"ekf2": (r.ekf2_t, r.ekf2_p, r.ekf2_v, r.ekf2_att_t, r.ekf2_euler),
                                    "ours": (r.ours_t, r.ours_p, r.ours_v, r.ours_t, r.ours_euler)}.items():
        ev = on(t, v) - tv
        ep = on(t, p) - tp
        ea = _wrap(on(ta, np.unwrap(eu, axis=0)) - np.unwrap(te, axis=0))
        res[name] = {"vel_rms": np.sqrt(np.mean(ev ** 2, axis=0)).tolist(),
                     "vel_bands": [band_std(ev[:, j], rate_hz) for j in range(3)],
                     "pos_wander": np.std(ep, axis=0).tolist(),
                     "att_rms_deg": np.degrees(np.sqrt(np.mean(ea ** 2, axis=0))).tolist()}
    return res

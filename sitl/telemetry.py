"""Telemetry messages of the fake vehicle, built from a :class:`~sitl.core.VehicleCore`.

Each builder takes ``(core, t_us)`` and returns a pymavlink message (or a list),
with simulation-time stamps. Position and attitude telemetry is the estimate
(what PX4 sends is its EKF output); the disturbance truth goes out as DEBUG_VECT
``DIST_F`` (force, m/s^2 NED), ``DIST_T`` (torque, rad/s^2 body) and ``WIND``
(m/s NED), all stamped with ``time_usec``.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as M

from px4_smc.frames import euler_to_quat
from px4_smc.model.mixer import pwm_from_virtual

__all__ = ["BUILDERS"]

_NAN4 = [math.nan] * 21


def _q(est):
    # est.quaternion's numbers, from plain floats (numpy scalars made it 8 us a message)
    return [float(c) for c in euler_to_quat(*np.asarray(est.euler, dtype=float).tolist())]


_I16, _I32 = (-32768, 32767), (-(2**31), 2**31 - 1)


def _sat(v: float, lim: tuple[int, int]) -> int:
    """An integer field, saturated to its range (a 400 m/s fall overflowed GLOBAL_POSITION_INT.vz's int16
    and the message could not be encoded; PX4 saturates the same way)."""
    return int(round(min(max(v, lim[0]), lim[1]))) if v == v else 0


def heartbeat(c, t_us):
    return c.heartbeat()


def attitude(c, t_us):
    e, r = c.est.euler, c.est.rates
    return c.mav.attitude_encode(t_us // 1000, e[0], e[1], e[2], r[0], r[1], r[2])


def attitude_quaternion(c, t_us):
    r = c.est.rates
    return c.mav.attitude_quaternion_encode(t_us // 1000, *_q(c.est), r[0], r[1], r[2], [0.0] * 4)


def local_position_ned(c, t_us):
    p, v = c.est.position - c.origin + c.local_offset, c.est.velocity
    return c.mav.local_position_ned_encode(t_us // 1000, p[0], p[1], p[2], v[0], v[1], v[2])


def global_position_int(c, t_us):
    est = c.est
    lat, lon, alt = c.geodetic(est.position)
    v = est.velocity
    hdg = int(round(math.degrees(est.euler[2]) % 360.0 * 100)) % 36000
    rel = (c.origin[2] - est.position[2]) * 1000.0
    return c.mav.global_position_int_encode(t_us // 1000, _sat(lat * 1e7, _I32), _sat(lon * 1e7, _I32),
                                            _sat(alt * 1000, _I32), _sat(rel, _I32), _sat(v[0] * 100, _I16),
                                            _sat(v[1] * 100, _I16), _sat(v[2] * 100, _I16), hdg)


def odometry(c, t_us):
    est = c.est
    p = est.position - c.origin + c.local_offset
    q = _q(est)
    w, x, y, z = q
    v = est.velocity
    # velocity in the body frame (child_frame_id BODY_FRD), as PX4 sends it: R^T v
    r11, r12, r13 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r21, r22, r23 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r31, r32, r33 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    vb = (r11 * v[0] + r21 * v[1] + r31 * v[2], r12 * v[0] + r22 * v[1] + r32 * v[2],
          r13 * v[0] + r23 * v[1] + r33 * v[2])
    r = est.rates
    return c.mav.odometry_encode(t_us, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD, p[0], p[1], p[2], q,
                                 vb[0], vb[1], vb[2], r[0], r[1], r[2], _NAN4, _NAN4, 0,
                                 getattr(M, "MAV_ESTIMATOR_TYPE_AUTOPILOT", 0), 100)


def highres_imu(c, t_us):
    imu, mag, baro = c.imu, c.mag, c.baro
    acc = imu.accel if imu is not None else (0.0, 0.0, -c.g)
    gyr = imu.gyro if imu is not None else (0.0, 0.0, 0.0)
    fld = mag.field if mag is not None else (0.0, 0.0, 0.0)
    press = baro.pressure if baro is not None else 1013.25
    alt = baro.altitude if baro is not None else 0.0
    temp = baro.temperature if baro is not None else 15.0
    return c.mav.highres_imu_encode(t_us, acc[0], acc[1], acc[2], gyr[0], gyr[1], gyr[2], fld[0], fld[1], fld[2],
                                    press, 0.0, alt, temp, 0x1FFF, 0)


def scaled_pressure(c, t_us):
    b = c.baro
    press = b.pressure if b is not None else 1013.25
    temp = b.temperature if b is not None else 15.0
    return c.mav.scaled_pressure_encode(t_us // 1000, press, 0.0, _sat(temp * 100, _I16), 0)


def gps_raw_int(c, t_us):
    g = c.gps
    if g is None:
        return c.mav.gps_raw_int_encode(t_us, 0, 0, 0, 0, 65535, 65535, 65535, 65535, 0)
    alt = _sat(g.alt_mm, _I32)
    # eph / epv = HDOP / VDOP x 100, h_acc / v_acc / vel_acc = eph / epv / s_variance in mm (mm/s), with
    # PX4 SIH's GPS figures (vehicle_gps_position of a SIH log: HDOP 0.7, VDOP 1.1, eph 0.9 m,
    # epv 1.78 m, s_variance 0.4 m/s, 10 satellites, fix 3)
    return c.mav.gps_raw_int_encode(int(g.t * 1e6), g.fix_type, _sat(g.lat_e7, _I32), _sat(g.lon_e7, _I32), alt,
                                    70, 110, _sat(g.ground_speed_cm_s, (0, 65534)), g.course_cdeg, g.satellites,
                                    alt, 900, 1780, 400, 0, 0)


def altitude(c, t_us):
    est = c.est
    amsl = c.home.alt - est.position[2]
    local = c.origin[2] - est.position[2]
    return c.mav.altitude_encode(t_us, amsl, amsl, local, local, math.nan, -1.0)


def home_position(c, t_us):
    lat, lon, alt = c.geodetic(c.origin)
    return c.mav.home_position_encode(_sat(lat * 1e7, _I32), _sat(lon * 1e7, _I32), _sat(alt * 1000, _I32),
                                      0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, t_us)


def sys_status(c, t_us):
    return c.mav.sys_status_encode(_SENSORS, _SENSORS, _SENSORS, 200, 16200, 500, 100, 0, 0, 0, 0, 0, 0)


def extended_sys_state(c, t_us):
    if not c.armed or c.landed_since_us is not None:
        landed = M.MAV_LANDED_STATE_ON_GROUND
    elif c.mode == "LAND":
        landed = M.MAV_LANDED_STATE_LANDING
    elif c.mode == "TAKEOFF":
        landed = M.MAV_LANDED_STATE_TAKEOFF
    else:
        landed = M.MAV_LANDED_STATE_IN_AIR
    return c.mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, landed)


def attitude_target(c, t_us):
    tg = c.target
    if tg is None:
        q, thrust = [1.0, 0.0, 0.0, 0.0], float(c.tau[0] - 1.0)
    else:
        q = list(getattr(tg, "quaternion", None) or euler_to_quat(*tg.euler))
        thrust = tg.thrust_normalized
    rs = c.rate_sp or (0.0, 0.0, 0.0)
    return c.mav.attitude_target_encode(t_us // 1000, 0, [float(x) for x in q], rs[0], rs[1], rs[2], thrust)


def servo_output_raw(c, t_us):
    pwm = pwm_from_virtual(c.tau) if c.armed else [c.vehicle.pwm_min] * 4
    vals = [int(round(min(max(x, 0), 65535))) for x in pwm] + [0] * 4
    return c.mav.servo_output_raw_encode(t_us & 0xFFFFFFFF, 0, *vals)


def timesync(c, t_us):
    return c.mav.timesync_encode(0, t_us * 1000)


def system_time(c, t_us):
    return c.mav.system_time_encode(_EPOCH_US + t_us, t_us // 1000)


def vfr_hud(c, t_us):
    est = c.est
    v = est.velocity
    hdg = int(round(math.degrees(est.euler[2]) % 360.0)) % 360
    throttle = int(round(min(max(c.tau[0] - 1.0, 0.0), 1.0) * 100)) if c.armed else 0
    gs = math.hypot(v[0], v[1])
    return c.mav.vfr_hud_encode(gs, gs, hdg, throttle, c.home.alt - est.position[2], -v[2])


def mission_current(c, t_us):
    return c.navigator.periodic()


def debug_vect(c, t_us):
    f, tq, w = c.force_dist, c.torque_dist, c.wind
    return [c.mav.debug_vect_encode(b"DIST_F", t_us, f[0], f[1], f[2]),
            c.mav.debug_vect_encode(b"DIST_T", t_us, tq[0], tq[1], tq[2]),
            c.mav.debug_vect_encode(b"WIND", t_us, w[0], w[1], w[2])]


_SENSORS = (1 | 2 | 4 | 8 | 32 | 0x8000 | 0x200000 | 0x10000000)
_EPOCH_US = 1735689600 * 1_000_000

BUILDERS = {
    "HEARTBEAT": heartbeat, "ATTITUDE": attitude, "ATTITUDE_QUATERNION": attitude_quaternion,
    "LOCAL_POSITION_NED": local_position_ned, "GLOBAL_POSITION_INT": global_position_int,
    "ODOMETRY": odometry, "HIGHRES_IMU": highres_imu, "SCALED_PRESSURE": scaled_pressure,
    "GPS_RAW_INT": gps_raw_int, "ALTITUDE": altitude, "HOME_POSITION": home_position,
    "SYS_STATUS": sys_status, "EXTENDED_SYS_STATE": extended_sys_state, "ATTITUDE_TARGET": attitude_target,
    "SERVO_OUTPUT_RAW": servo_output_raw, "TIMESYNC": timesync, "SYSTEM_TIME": system_time,
    "DEBUG_VECT": debug_vect, "VFR_HUD": vfr_hud, "MISSION_CURRENT": mission_current,
}

"""The fake vehicle's ULog: one .ulg per flight (arm to disarm), as PX4's SDLOG_MODE 0.

Topics (PX4 names and schemas from :mod:`px4_smc.logs.px4_topics`):
``vehicle_local_position``, ``vehicle_attitude``, ``vehicle_attitude_setpoint``,
``vehicle_rates_setpoint``, ``actuator_outputs`` (PWM, us), ``actuator_motors``
(normalised), ``sensor_combined``, ``vehicle_status`` (on change and at 1 Hz), plus
the ground truth as PX4 SITL logs it (``vehicle_local_position_groundtruth``,
``vehicle_attitude_groundtruth``) and ``sim_disturbance`` (force m/s^2 NED,
torque rad/s^2 body, wind m/s NED). Timestamps are simulation time (us since
boot), so a lockstep run gives the same file byte for byte. The writer hands data
to the OS every 0.2 s of wall time, so a killed vehicle leaves a readable log.
"""

from __future__ import annotations

import math
from pathlib import Path

from px4_smc.frames import euler_to_quat
from px4_smc.logs import PX4_TOPIC_SCHEMAS, ULogWriter

__all__ = ["FlightLog"]

_DIST_SCHEMA = (("timestamp", "uint64_t"), ("force", "float[3]"), ("torque", "float[3]"), ("wind", "float[3]"))


class FlightLog:
    """Writes one flight.

    Parameters
    ----------
    path : path-like
        The .ulg file.
    t_us : int
        Start time (us since boot).
    params : mapping
        Parameter values recorded in the log header.
    info : mapping
        Information messages (sys_name, ...).
    """

    def __init__(self, path, t_us: int, params, info):
        self.path = Path(path)
        self.w = ULogWriter(self.path, start_timestamp_us=int(t_us))
        for k, v in info.items():
            self.w.add_info(k, v)
        for name, (value, is_int) in params.items():
            self.w.add_parameter(name, int(value) if is_int else float(value))
        t = {}
        for name in ("vehicle_local_position", "vehicle_attitude", "vehicle_attitude_setpoint",
                     "vehicle_rates_setpoint", "actuator_outputs", "actuator_motors", "sensor_combined",
                     "vehicle_status"):
            t[name] = self.w.add_topic(name, PX4_TOPIC_SCHEMAS[name])
        t["vehicle_local_position_groundtruth"] = self.w.add_topic(
            "vehicle_local_position_groundtruth", PX4_TOPIC_SCHEMAS["vehicle_local_position"])
        t["vehicle_attitude_groundtruth"] = self.w.add_topic(
            "vehicle_attitude_groundtruth", PX4_TOPIC_SCHEMAS["vehicle_attitude"])
        t["sim_disturbance"] = self.w.add_topic("sim_disturbance", _DIST_SCHEMA)
        self.t = t

    def status(self, t_us: int, nav_state: int, armed: bool, armed_time_us: int, failsafe: bool) -> None:
        """A vehicle_status sample."""
        self.t["vehicle_status"].write(
            t_us, arming_state=2 if armed else 1, nav_state=nav_state, nav_state_user_intention=nav_state,
            armed_time=armed_time_us, nav_state_timestamp=t_us, failsafe=failsafe, vehicle_type=1,
            system_type=2, system_id=1, component_id=1)

    def sample(self, t_us: int, est, state, target, rate_sp, tau, motors, pwm, imu, dist) -> None:
        """One sample of every periodic topic (called at the log rate)."""
        t = self.t
        p, v = est.position, est.velocity
        t["vehicle_local_position"].write(
            t_us, timestamp_sample=t_us, x=p[0], y=p[1], z=p[2], vx=v[0], vy=v[1], vz=v[2], z_deriv=v[2],
            heading=est.euler[2], xy_valid=True, z_valid=True, v_xy_valid=True, v_z_valid=True)
        t["vehicle_attitude"].write(t_us, timestamp_sample=t_us, q=tuple(est.quaternion),
                                    delta_q_reset=(1.0, 0.0, 0.0, 0.0))
        t["vehicle_local_position_groundtruth"].write(
            t_us, timestamp_sample=t_us, x=state[0], y=state[1], z=state[2], vx=state[3], vy=state[4],
            vz=state[5], z_deriv=state[5], heading=state[8], xy_valid=True, z_valid=True, v_xy_valid=True,
            v_z_valid=True)
        t["vehicle_attitude_groundtruth"].write(t_us, timestamp_sample=t_us,
                                                q=tuple(euler_to_quat(state[6], state[7], state[8])),
                                                delta_q_reset=(1.0, 0.0, 0.0, 0.0))
        if target is not None:
            thr = target.thrust_normalized
            q_d = getattr(target, "quaternion", None) or tuple(euler_to_quat(*target.euler))
            t["vehicle_attitude_setpoint"].write(
                t_us, roll_body=target.euler[0], pitch_body=target.euler[1], yaw_body=target.euler[2],
                yaw_sp_move_rate=target.euler_rate[2], q_d=tuple(q_d), thrust_body=(0.0, 0.0, -thr))
        if rate_sp is not None:
            t["vehicle_rates_setpoint"].write(t_us, roll=rate_sp[0], pitch=rate_sp[1], yaw=rate_sp[2],
                                              thrust_body=(0.0, 0.0, -(tau[0] - 1.0)))
        t["actuator_outputs"].write(t_us, noutputs=4, output=tuple(pwm) + (0.0,) * 12)
        t["actuator_motors"].write(t_us, timestamp_sample=t_us, control=tuple(motors) + (math.nan,) * 8)
        if imu is not None:
            t["sensor_combined"].write(t_us, gyro_rad=imu.gyro, accelerometer_m_s2=imu.accel,
                                       gyro_integral_dt=4000, accelerometer_integral_dt=4000)
        f, tq, w = dist
        t["sim_disturbance"].write(t_us, force=tuple(f), torque=tuple(tq), wind=tuple(w))

    def message(self, t_us: int, level: str, text: str) -> None:
        """A logged string (what the vehicle also says in STATUSTEXT)."""
        self.w.log(level, text, t_us)

    def close(self) -> None:
        """Finish the file."""
        self.w.close()

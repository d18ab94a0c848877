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

:class:`FlightRecorder` is the vehicle's logger around it: one log per flight in a folder, the
samples at the log rate, vehicle_status on change and at 1 Hz, and a write error (full disk,
quota) that stops logging once, said once, while the vehicle flies on (PX4's logger does so).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

from px4_smc.frames import euler_to_quat
from px4_smc.logs import PX4_TOPIC_SCHEMAS, ULogWriter

__all__ = ["FlightLog", "FlightRecorder", "GuardedLog"]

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


class GuardedLog:
    """A FlightLog whose first write error (``ULogWriteError``: full disk, quota) is reported once and
    turns every later call into a no-op; the file stays readable up to its last whole flush."""

    __slots__ = ("_log", "_on_error", "_dead")

    def __init__(self, log, on_error) -> None:
        self._log, self._on_error, self._dead = log, on_error, False

    @property
    def path(self) -> Path:
        """The .ulg file."""
        return self._log.path

    def _call(self, name: str, *args):
        if self._dead:
            return None
        try:
            return getattr(self._log, name)(*args)
        except OSError as exc:
            self._dead = True
            try:
                self._log.close()
            except OSError:
                pass
            self._on_error(exc)
            return None

    def sample(self, *args):
        return self._call("sample", *args)

    def status(self, *args):
        return self._call("status", *args)

    def message(self, *args):
        return self._call("message", *args)

    def close(self):
        return self._call("close")


class FlightRecorder:
    """The vehicle's logger: ``flight_NNN.ulg`` per flight (arm to disarm) in ``log_dir``.

    Parameters
    ----------
    log_dir : path-like or None
        Where the logs go; None: no logging.
    interval_us : int
        The log's sample interval (us).
    status : callable
        ``status()`` -> (nav_state, armed, arm time us, failsafe): the vehicle_status to record.
    on_error : callable
        ``on_error(exc)``, once logging has stopped on a write error (the vehicle says so).
    """

    def __init__(self, log_dir, interval_us: int, status: Callable[[], tuple], on_error: Callable) -> None:
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.interval_us = interval_us
        self._status, self._on_error = status, on_error
        #: The open flight's log (None between flights, without a folder, after a write error).
        self.log: GuardedLog | None = None
        #: When the next sample is due (us).
        self.next_us = 0
        self.flights = 0
        self.paths: list[Path] = []
        #: Log writes that failed (logging then stops; the vehicle flies on).
        self.errors = 0

    def open(self, t_us: int, params: dict, info: dict) -> None:
        """Start the next flight's log (closing an open one); the first sample is due at ``t_us``."""
        if self.log_dir is None:
            return
        self.close(t_us)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.flights += 1
        path = self.log_dir / f"flight_{self.flights:03d}.ulg"
        try:
            self.log = GuardedLog(FlightLog(path, t_us, params, info), self._failed)
        except OSError as exc:  # no room even for the header: fly without a log
            self._failed(exc)
            return
        self.paths.append(path)
        self.next_us = t_us

    def close(self, t_us: int) -> None:
        """Finish the open log (if any) with a last vehicle_status."""
        log, self.log = self.log, None
        if log is not None:
            log.status(t_us, *self._status())
            log.close()

    def _failed(self, exc: OSError) -> None:
        """A log write failed (full disk, quota): logging stops, the vehicle flies on, as PX4's logger."""
        self.log = None
        self.errors += 1
        self._on_error(exc)

    def status(self, t_us: int) -> None:
        """A vehicle_status sample now (a mode or arming change)."""
        if self.log is not None:
            self.log.status(t_us, *self._status())

    def message(self, t_us: int, level: str, text: str) -> None:
        """Log a string (what the vehicle says in STATUSTEXT)."""
        if self.log is not None:
            self.log.message(t_us, level, text)

    def sample(self, t_us: int, *fields) -> None:
        """One sample of the periodic topics (:meth:`FlightLog.sample`'s fields), vehicle_status at
        each whole second; the next sample is due one interval later."""
        log = self.log
        log.sample(t_us, *fields)
        if (t_us // 1_000_000) != ((t_us - self.interval_us) // 1_000_000):
            log.status(t_us, *self._status())
        self.next_us = t_us + self.interval_us

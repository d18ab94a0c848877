"""PX4 topic schemas for the logs written by the fake vehicle and the offboard node.

Each schema is a tuple of ``(field_name, ulog_type)`` pairs for
:meth:`px4_smc.logs.ULogWriter.add_topic`. Field names and types follow the
PX4 uORB message definitions (``msg/*.msg`` of PX4-Autopilot, v1.14-v1.15
layout; ``float32`` -> ``float``, ``float64`` -> ``double``); each is the
subset of fields this project fills. Fields left out are simply not logged,
which every ULog reader (pyulog, Flight Review, PlotJuggler and
:func:`px4_smc.logs.load_flight`) handles, since ULog is self-describing.

Units (PX4 conventions): timestamps in us since boot, positions in m (NED),
velocities in m/s, accelerations in m/s^2, angles in rad, rates in rad/s,
quaternions ``[w, x, y, z]`` body FRD -> NED, thrust normalised in [-1, 1]
in the body FRD frame (hover thrust has negative z), ``actuator_outputs``
in the mixer's output units (PWM us for the paper's mixer).

Examples
--------
>>> from px4_smc.logs import ULogWriter, PX4_TOPIC_SCHEMAS
>>> with ULogWriter("flight.ulg") as w:                  # doctest: +SKIP
...     lpos = w.add_topic("vehicle_local_position",
...                        PX4_TOPIC_SCHEMAS["vehicle_local_position"])
...     lpos.write(1000, x=0.0, y=0.0, z=-1.0, xy_valid=True, z_valid=True)
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["PX4_TOPIC_SCHEMAS", "ARMING_STATE_DISARMED", "ARMING_STATE_ARMED", "NAV_STATE"]

#: ``vehicle_status.arming_state`` values.
ARMING_STATE_DISARMED = 1
ARMING_STATE_ARMED = 2

#: ``vehicle_status.nav_state`` values the project uses.
NAV_STATE = MappingProxyType(
    {
        "MANUAL": 0,
        "ALTCTL": 1,
        "POSCTL": 2,
        "AUTO_MISSION": 3,
        "AUTO_LOITER": 4,
        "AUTO_RTL": 5,
        "ACRO": 10,
        "DESCEND": 12,
        "TERMINATION": 13,
        "OFFBOARD": 14,
        "STAB": 15,
        "AUTO_TAKEOFF": 17,
        "AUTO_LAND": 18,
    }
)

_SCHEMAS = {
    # EKF output: NED position / velocity / acceleration of the vehicle.
    "vehicle_local_position": (
        ("timestamp", "uint64_t"),
        ("timestamp_sample", "uint64_t"),
        ("x", "float"),
        ("y", "float"),
        ("z", "float"),
        ("vx", "float"),
        ("vy", "float"),
        ("vz", "float"),
        ("z_deriv", "float"),
        ("ax", "float"),
        ("ay", "float"),
        ("az", "float"),
        ("heading", "float"),
        ("eph", "float"),
        ("epv", "float"),
        ("evh", "float"),
        ("evv", "float"),
        ("xy_valid", "bool"),
        ("z_valid", "bool"),
        ("v_xy_valid", "bool"),
        ("v_z_valid", "bool"),
    ),
    # Position controller's target (what the tracking metrics compare against).
    "vehicle_local_position_setpoint": (
        ("timestamp", "uint64_t"),
        ("x", "float"),
        ("y", "float"),
        ("z", "float"),
        ("vx", "float"),
        ("vy", "float"),
        ("vz", "float"),
        ("acceleration", "float[3]"),
        ("thrust", "float[3]"),
        ("yaw", "float"),
        ("yawspeed", "float"),
    ),
    # Offboard / scenario trajectory (PX4 >= 1.13 layout; NaN = not controlled).
    "trajectory_setpoint": (
        ("timestamp", "uint64_t"),
        ("position", "float[3]"),
        ("velocity", "float[3]"),
        ("acceleration", "float[3]"),
        ("jerk", "float[3]"),
        ("yaw", "float"),
        ("yawspeed", "float"),
    ),
    "vehicle_attitude": (
        ("timestamp", "uint64_t"),
        ("timestamp_sample", "uint64_t"),
        ("q", "float[4]"),
        ("delta_q_reset", "float[4]"),
        ("quat_reset_counter", "uint8_t"),
    ),
    # The SMC's outer loop output. roll/pitch/yaw_body are kept (PX4 <= 1.13
    # and current main) because the paper's laws produce Euler angles.
    "vehicle_attitude_setpoint": (
        ("timestamp", "uint64_t"),
        ("roll_body", "float"),
        ("pitch_body", "float"),
        ("yaw_body", "float"),
        ("yaw_sp_move_rate", "float"),
        ("q_d", "float[4]"),
        ("thrust_body", "float[3]"),
        ("reset_integral", "bool"),
        ("fw_control_yaw_wheel", "bool"),
    ),
    "vehicle_rates_setpoint": (
        ("timestamp", "uint64_t"),
        ("roll", "float"),
        ("pitch", "float"),
        ("yaw", "float"),
        ("thrust_body", "float[3]"),
        ("reset_integral", "bool"),
    ),
    # Body rates feedback (the inner loop's measured state).
    "vehicle_angular_velocity": (
        ("timestamp", "uint64_t"),
        ("timestamp_sample", "uint64_t"),
        ("xyz", "float[3]"),
        ("xyz_derivative", "float[3]"),
    ),
    # Mixer output; multi_id 0 = main outputs.
    "actuator_outputs": (
        ("timestamp", "uint64_t"),
        ("noutputs", "uint32_t"),
        ("output", "float[16]"),
    ),
    # Normalised motor commands [0, 1] (PX4 >= 1.13 control allocation).
    "actuator_motors": (
        ("timestamp", "uint64_t"),
        ("timestamp_sample", "uint64_t"),
        ("reversible_flags", "uint16_t"),
        ("control", "float[12]"),
    ),
    "sensor_combined": (
        ("timestamp", "uint64_t"),
        ("gyro_rad", "float[3]"),
        ("gyro_integral_dt", "uint32_t"),
        ("accelerometer_timestamp_relative", "int32_t"),
        ("accelerometer_m_s2", "float[3]"),
        ("accelerometer_integral_dt", "uint32_t"),
        ("accelerometer_clipping", "uint8_t"),
        ("gyro_clipping", "uint8_t"),
        ("accel_calibration_count", "uint8_t"),
        ("gyro_calibration_count", "uint8_t"),
    ),
    # Publish on change (arming, mode) and at ~1-2 Hz otherwise, as PX4 does.
    "vehicle_status": (
        ("timestamp", "uint64_t"),
        ("armed_time", "uint64_t"),
        ("takeoff_time", "uint64_t"),
        ("nav_state_timestamp", "uint64_t"),
        ("arming_state", "uint8_t"),
        ("latest_arming_reason", "uint8_t"),
        ("latest_disarming_reason", "uint8_t"),
        ("nav_state_user_intention", "uint8_t"),
        ("nav_state", "uint8_t"),
        ("failure_detector_status", "uint16_t"),
        ("hil_state", "uint8_t"),
        ("vehicle_type", "uint8_t"),
        ("failsafe", "bool"),
        ("failsafe_and_user_took_over", "bool"),
        ("system_type", "uint8_t"),
        ("system_id", "uint8_t"),
        ("component_id", "uint8_t"),
    ),
}

#: Topic name -> schema, read-only.
PX4_TOPIC_SCHEMAS = MappingProxyType(_SCHEMAS)

"""The offboard node's ULog: its topics, and PX4's topics of the same quantities.

The node writes its own topics (``offboard_*``: what the law saw and sent, in the
law's terms) and, beside them, the PX4 topics a PX4 user's tools plot for the same
quantities, with PX4's field names (:data:`px4_smc.logs.PX4_TOPIC_SCHEMAS`), so
the log opens in pyulog, PlotJuggler and Flight Review with their standard plots:

==================================  ==================================================
node topic                          also written as (PX4 topic: fields)
==================================  ==================================================
``offboard_estimate``               ``vehicle_local_position``: x, y, z, vx, vy, vz,
                                    heading (= yaw), the *_valid flags;
                                    ``vehicle_attitude``: q (from roll, pitch, yaw)
``offboard_reference``              ``trajectory_setpoint``: position, velocity, yaw
                                    (acceleration, jerk, yawspeed NaN: not logged)
``offboard_attitude_target``        ``vehicle_attitude_setpoint``: q_d, roll_body,
                                    pitch_body, yaw_body, thrust_body = (0, 0, -thrust)
==================================  ==================================================

Every PX4 sample has the timestamp of the node sample it comes from and the same
float32 values (the quaternion of ``vehicle_attitude`` is computed from the logged
Euler angles). Units as PX4: m, m/s, rad, NED, body FRD, normalised thrust.

:func:`open_node_log` returns the writer and the topic handles the node writes
with ``handle.write(timestamp_us, flat_values)``; a handle with PX4 counterparts
writes them too, so the node's code does not change with the schema.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..frames import euler_to_quat
from .px4_topics import PX4_TOPIC_SCHEMAS
from .ulog_writer import ULogTopic, ULogWriter

__all__ = ["CTL_KEYS", "IO_EST_KEYS", "IO_SP_KEYS", "IO_FIELDS", "NODE_LOG_SCHEMAS", "NODE_TOPICS", "topic_name",
           "PX4_MIRRORS", "open_node_log"]

_F = "float"

#: The observers and surfaces of ``offboard_controller``.
CTL_KEYS = ("s_x", "s_y", "s_z", "d_x", "d_y", "d_z")

#: ``offboard_law_io``: control_step's inputs (t, dt [s], estimate, setpoint), then what was sent; double
#: (float32 would round the Euler angles computed from the quaternion and the scenario's reference).
#: ``offboard_law_io``'s estimate (NED m, m/s, rad, rad/s) and setpoint (with its feed-forward) fields.
IO_EST_KEYS = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed")
IO_SP_KEYS = ("sp_x", "sp_y", "sp_z", "sp_vx", "sp_vy", "sp_vz", "sp_ax", "sp_ay", "sp_az", "sp_yaw", "sp_yawspeed",
              "sp_yawaccel")
IO_FIELDS = tuple([(n, "double") for n in ("t", "dt", *IO_EST_KEYS, *IO_SP_KEYS)]
                  + [("q_d", "double[4]")]
                  + [(n, "double") for n in ("roll_d", "pitch_d", "yaw_d", "thrust", "tau_thrust", "thrust_raw")]
                  + [("supervisor_flags", "uint8_t")])

#: The node's topics: key (as the node writes them) -> (ULog topic name, fields).
NODE_LOG_SCHEMAS: Mapping[str, tuple[str, tuple[tuple[str, str], ...]]] = {
    "est": ("offboard_estimate", tuple((n, _F) for n in ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
                                                         "rollspeed", "pitchspeed", "yawspeed"))),
    "sp": ("offboard_reference", (("t_scenario", _F), ("x", _F), ("y", _F), ("z", _F), ("vx", _F), ("vy", _F),
                                  ("vz", _F), ("yaw", _F))),
    "att": ("offboard_attitude_target", (("q_d", "float[4]"), ("thrust", _F), ("roll_d", _F), ("pitch_d", _F),
                                         ("yaw_d", _F), ("tau_thrust", _F), ("thrust_raw", _F),
                                         ("supervisor_flags", "uint8_t"))),
    "ctl": ("offboard_controller", tuple((k, _F) for k in CTL_KEYS)),
    "lat": ("offboard_latency", (("telemetry_to_setpoint_us", "uint32_t"),)),
    # PX4's own topic and field names, so replay finds the armed and mode intervals as in a PX4 log
    "status": ("vehicle_status", (("arming_state", "uint8_t"), ("nav_state", "uint8_t"))),
    "io": ("offboard_law_io", IO_FIELDS),
    "dc": ("offboard_delay_compensation", (("horizon_s", _F), ("x", _F), ("y", _F), ("z", _F), ("vx", _F),
                                           ("vy", _F), ("vz", _F))),
}



def topic_name(key: str) -> str:
    """The ULog topic name of the node's topic ``key`` (a key of :data:`NODE_LOG_SCHEMAS`)."""
    return NODE_LOG_SCHEMAS[key][0]


#: The node's own topics a reader asks for (``load_flight(..., extra_topics=NODE_TOPICS)``) to score and re-run.
NODE_TOPICS = tuple(topic_name(k) for k in ("io", "est", "sp", "att", "ctl"))

_NAN3 = (math.nan,) * 3


def _f32(v: Sequence[float]) -> list[float]:
    """The values as the float32 fields of the node's own topic hold them (the PX4 copy must equal them);
    one array for all, as ``float(np.float32(x))`` each (the same rounding), at a third of its cost."""
    return np.array(v, dtype=np.float32).tolist()


def _local_position(ts: int, v: Sequence[float]) -> dict[str, Any]:
    x, y, z, vx, vy, vz, _r, _p, yaw = v[:9]
    return {"timestamp_sample": ts, "x": x, "y": y, "z": z, "vx": vx, "vy": vy, "vz": vz, "heading": yaw,
            "xy_valid": True, "z_valid": True, "v_xy_valid": True, "v_z_valid": True}


def _attitude(ts: int, v: Sequence[float]) -> dict[str, Any]:
    # from the float32 Euler angles offboard_estimate holds, so both topics describe one attitude
    phi, theta, psi = _f32(v[6:9])
    q = euler_to_quat(phi, theta, psi)
    return {"timestamp_sample": ts, "q": tuple(q.tolist()), "delta_q_reset": (0.0, 0.0, 0.0, 0.0)}


def _trajectory_setpoint(_ts: int, v: Sequence[float]) -> dict[str, Any]:
    _ts, x, y, z, vx, vy, vz, yaw = v[:8]
    return {"position": (x, y, z), "velocity": (vx, vy, vz), "acceleration": _NAN3, "jerk": _NAN3, "yaw": yaw,
            "yawspeed": math.nan}


def _attitude_setpoint(_ts: int, v: Sequence[float]) -> dict[str, Any]:
    q = tuple(v[:4])
    thrust, roll, pitch, yaw = v[4:8]
    return {"roll_body": roll, "pitch_body": pitch, "yaw_body": yaw, "yaw_sp_move_rate": math.nan, "q_d": q,
            "thrust_body": (0.0, 0.0, -thrust)}


#: Node topic key -> the PX4 topics written from each of its samples, with the conversion of its flat values.
PX4_MIRRORS: Mapping[str, tuple[tuple[str, Callable[[int, Sequence[float]], dict[str, Any]]], ...]] = {
    "est": (("vehicle_local_position", _local_position), ("vehicle_attitude", _attitude)),
    "sp": (("trajectory_setpoint", _trajectory_setpoint),),
    "att": (("vehicle_attitude_setpoint", _attitude_setpoint),),
}


class _Mirrored:
    """A node topic whose every sample is also written as its PX4 topics (same timestamp)."""

    __slots__ = ("own", "mirrors")

    def __init__(self, own: ULogTopic, mirrors: tuple[tuple[ULogTopic, Callable], ...]):
        self.own = own
        self.mirrors = mirrors

    def write(self, timestamp_us: int, values: Sequence[float]) -> None:
        self.own.write(timestamp_us, values)
        for topic, convert in self.mirrors:
            topic.write(timestamp_us, convert(timestamp_us, values))


def open_node_log(path: str | os.PathLike, start_timestamp_us: int, *, info: Mapping[str, str],
                  parameters: Mapping[str, float], topics: Sequence[str]) -> tuple[ULogWriter, dict[str, Any]]:
    """Open the node's ULog with its topics ``topics`` (keys of :data:`NODE_LOG_SCHEMAS`) and their PX4 copies.

    Parameters
    ----------
    path : path-like
        The .ulg to write.
    start_timestamp_us : int
        ULog header timestamp [us, the vehicle's clock].
    info : mapping
        Info messages (key -> string).
    parameters : mapping
        Parameters (name -> value), written as float.
    topics : sequence of str
        Which node topics to declare, e.g. ``("est", "sp", "ctl", "lat", "status")``.

    Returns
    -------
    (ULogWriter, dict)
        The writer and, per key, a handle with ``write(timestamp_us, flat_values)``.
    """
    w = ULogWriter(path, start_timestamp_us=start_timestamp_us)
    for k, v in info.items():
        w.add_info(k, v)
    for k, v in parameters.items():
        w.add_parameter(k, float(v))
    out: dict[str, Any] = {}
    for key in topics:
        name, fields = NODE_LOG_SCHEMAS[key]
        own = w.add_topic(name, fields)
        mirrors = tuple((w.add_topic(px4, PX4_TOPIC_SCHEMAS[px4]), conv) for px4, conv in PX4_MIRRORS.get(key, ()))
        out[key] = _Mirrored(own, mirrors) if mirrors else own
    return w, out

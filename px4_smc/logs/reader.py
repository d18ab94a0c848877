"""Read PX4 ULog (.ulg) files into a small, clean :class:`Flight`.

The reader wraps :class:`pyulog.ULog` and maps the topics that the project's
metrics and replay use onto plain numpy time series, coping with the topic
layouts of PX4 releases from 2017 to today:

=============================  ===============================================
Flight attribute               PX4 source, in order of preference
=============================  ===============================================
``local_position``             ``vehicle_local_position`` (x, y, z, vx, vy, vz)
``position_setpoint``          ``vehicle_local_position_setpoint`` (x, y, z,
                               vx, vy, vz, yaw), else ``trajectory_setpoint``
                               (x, y, z, ... or position[3], velocity[3], yaw)
``attitude``                   ``vehicle_attitude`` q[4]; else its roll/pitch/
                               yaw (2016); else ``control_state`` q[4] (2017)
``attitude_setpoint``          ``vehicle_attitude_setpoint``: q_d[4] where valid,
                               else roll_body/pitch_body/yaw_body; thrust_body[3]
                               or the old scalar ``thrust``
``rates_setpoint``             ``vehicle_rates_setpoint`` roll, pitch, yaw;
                               thrust_body[3] or scalar ``thrust``
``actuator_outputs``           ``actuator_outputs`` output[i], every instance
``sensor_combined``            ``sensor_combined`` gyro_rad[3] (or gyro_rad_s),
                               accelerometer_m_s2[3]
``status``                     ``vehicle_status`` arming_state, nav_state
``messages``                   logged strings ('L' and tagged 'C')
=============================  ===============================================

Conventions: time ``t`` is in seconds since the log start (the ULog header
timestamp), so samples logged just before the header have small negative
times; positions in m (NED, local frame), velocities in m/s, angles in rad,
angular rates in rad/s, accelerations in m/s^2, quaternions ``[w, x, y, z]``
(Hamilton, body FRD -> NED, as PX4), Euler angles ZYX (roll, pitch, yaw).
All arrays are ``float64`` copies (float32 log values are converted exactly).

Errors: :func:`load_flight` raises only :class:`ULogReadError` (one line:
file and what went wrong) when nothing can be read. A log that can be read
in part (truncated, corrupted messages, a topic with unexpected fields) gives
a :class:`Flight` with ``partial=True``; ``notes`` says what was missing or
could not be read.
"""

from __future__ import annotations

import contextlib
import io
import math
import mmap
import os
import re
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pyulog import ULog, ULogException

from ..frames import quats_to_euler
from ..io_util import clean_text
from .px4_topics import ARMING_STATE_ARMED

__all__ = [
    "ULogReadError",
    "Flight",
    "LocalPosition",
    "PositionSetpoint",
    "Attitude",
    "AttitudeSetpoint",
    "RatesSetpoint",
    "ActuatorOutputs",
    "SensorCombined",
    "VehicleStatus",
    "ModeChange",
    "LogMessage",
    "TopicSeries",
    "load_flight",
    "nav_state_name",
    "FLIGHT_TOPICS",
]

#: Topics :func:`load_flight` reads (pyulog is asked for these only).
FLIGHT_TOPICS: tuple[str, ...] = (
    "vehicle_local_position",
    "vehicle_local_position_setpoint",
    "trajectory_setpoint",
    "vehicle_attitude",
    "control_state",
    "vehicle_attitude_setpoint",
    "vehicle_rates_setpoint",
    "actuator_outputs",
    "sensor_combined",
    "vehicle_status",
)


# vehicle_status.nav_state names (PX4 NAVIGATION_STATE_*; 6-9 and 16 were
# renamed or retired over the releases, the newest meaning is given).
_NAV_STATE_NAMES = {
    0: "MANUAL",
    1: "ALTCTL",
    2: "POSCTL",
    3: "AUTO_MISSION",
    4: "AUTO_LOITER",
    5: "AUTO_RTL",
    6: "POSITION_SLOW",
    7: "AUTO_RTGS",
    8: "AUTO_LANDENGFAIL",
    9: "AUTO_LANDGPSFAIL",
    10: "ACRO",
    12: "DESCEND",
    13: "TERMINATION",
    14: "OFFBOARD",
    15: "STAB",
    16: "RATTITUDE",
    17: "AUTO_TAKEOFF",
    18: "AUTO_LAND",
    19: "AUTO_FOLLOW_TARGET",
    20: "AUTO_PRECLAND",
    21: "ORBIT",
    22: "AUTO_VTOL_TAKEOFF",
}

_LEVEL_NAMES = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")
_MSG_TYPES = frozenset(b"BFIMPQARDLCSO")
_NO_SUBSCRIPTION = re.compile(r"no subscription found for message id (\d+)")


class ULogReadError(Exception):
    """A ULog file could not be read at all.

    ``str(error)`` is one line: ``"<path>: <what went wrong>"``.

    Attributes
    ----------
    path : str
        The file.
    reason : str
        What went wrong.
    """

    def __init__(self, path: str | os.PathLike, reason: str):
        self.path = os.fspath(path)
        self.reason = " ".join(str(reason).split())  # one line
        super().__init__(f"{self.path}: {self.reason}")


# --------------------------------------------------------------------------
# result types


@dataclass(frozen=True, eq=False)
class LocalPosition:
    """``vehicle_local_position``: NED position [m] and velocity [m/s] at t [s]."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray


@dataclass(frozen=True, eq=False)
class PositionSetpoint:
    """Local position setpoint: NED position [m], velocity [m/s], yaw [rad].

    PX4 uses NaN for components it does not control; they are kept. ``source``
    names the topic it was read from.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    yaw: np.ndarray
    source: str


@dataclass(frozen=True, eq=False)
class Attitude:
    """Attitude at t [s]: quaternion ``q`` (N x 4, [w, x, y, z]) and ZYX Euler [rad].

    ``q`` is NaN where the source only had Euler angles. ``source`` names the topic.
    """

    t: np.ndarray
    q: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    source: str


@dataclass(frozen=True, eq=False)
class AttitudeSetpoint:
    """``vehicle_attitude_setpoint`` at t [s].

    ``q_d`` (N x 4, NaN where absent/invalid) and roll/pitch/yaw [rad] (from
    ``q_d`` where valid, else the old ``*_body`` fields); ``thrust_body``
    (N x 3, normalised, FRD: hover thrust is negative z). Old logs' scalar
    ``thrust`` (0..1, upwards) is mapped to ``[0, 0, -thrust]``.
    """

    t: np.ndarray
    q_d: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    thrust_body: np.ndarray


@dataclass(frozen=True, eq=False)
class RatesSetpoint:
    """``vehicle_rates_setpoint``: body rates [rad/s], ``thrust_body`` (N x 3, normalised)."""

    t: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    thrust_body: np.ndarray


@dataclass(frozen=True, eq=False)
class ActuatorOutputs:
    """One ``actuator_outputs`` instance: ``output`` (N x k, PWM us or normalised,
    as the mixer wrote it) and ``noutputs`` (N,) at t [s]."""

    t: np.ndarray
    output: np.ndarray
    noutputs: np.ndarray
    multi_id: int


@dataclass(frozen=True, eq=False)
class SensorCombined:
    """``sensor_combined``: ``gyro`` [rad/s] and ``accel`` [m/s^2], N x 3, FRD, at t [s]."""

    t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True, eq=False)
class VehicleStatus:
    """``vehicle_status``: ``arming_state``, ``nav_state`` (int64) and ``armed`` (bool) at t [s]."""

    t: np.ndarray
    arming_state: np.ndarray
    nav_state: np.ndarray
    armed: np.ndarray


@dataclass(frozen=True)
class ModeChange:
    """A ``nav_state`` in force from ``t`` [s] on (the first entry is the initial mode)."""

    t: float
    nav_state: int
    name: str


@dataclass(frozen=True)
class LogMessage:
    """A logged string: ``t`` [s from log start], ``timestamp_us`` [us, log time
    base], ``level`` 0 (EMERGENCY) .. 7 (DEBUG), ``level_name``, ``text``, ``tag``
    (None for untagged messages)."""

    t: float
    timestamp_us: int
    level: int
    level_name: str
    text: str
    tag: int | None = None


@dataclass(frozen=True, eq=False)
class TopicSeries:
    """Raw fields of an extra topic: ``t`` [s] and ``fields`` (name -> array, as logged)."""

    name: str
    multi_id: int
    t: np.ndarray
    fields: Mapping[str, np.ndarray]


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight log, reduced to what the project's metrics use.

    Attributes
    ----------
    path : str
        The file read.
    start_timestamp_us : int
        ULog header timestamp [us] (time base of the log, PX4: since boot).
    duration : float
        Time of the last sample among the series read [s since log start]
        (0.0 if there are none).
    local_position, position_setpoint, attitude, attitude_setpoint,
    rates_setpoint, sensor_combined, status :
        Time series, or None if absent (see ``notes``).
    actuator_outputs : dict of int -> ActuatorOutputs
        By multi_id (empty if absent).
    mode_changes : tuple of ModeChange
        nav_state history, initial mode first.
    arm_times, disarm_times : tuple of float
        Times [s] of arming / disarming transitions seen in vehicle_status.
    armed_at_start : bool or None
        Whether the first vehicle_status sample is armed (None if no status).
    messages : tuple of LogMessage
        All logged strings, in time order.
    info : dict
        ULog information messages (sys_name, ver_hw, ver_sw, ...).
    parameters : dict
        Initial parameter values.
    changed_parameters : tuple of (float, str, value)
        Parameter changes: (t [s], name, value).
    topics : tuple of (str, int, int)
        (name, multi_id, number of samples) of every topic read.
    formats : tuple of str
        Names of all message formats defined in the log (every topic it can
        contain, read or not).
    extra : dict of (str, int) -> TopicSeries
        Topics requested with ``load_flight(..., extra_topics=...)``.
    partial : bool
        True if the file is truncated or corrupted, or some data could not be
        read; the series hold what could be read.
    notes : tuple of str
        What was missing or could not be read, one line each.
    """

    path: str
    start_timestamp_us: int
    duration: float
    local_position: LocalPosition | None
    position_setpoint: PositionSetpoint | None
    attitude: Attitude | None
    attitude_setpoint: AttitudeSetpoint | None
    rates_setpoint: RatesSetpoint | None
    actuator_outputs: dict[int, ActuatorOutputs]
    sensor_combined: SensorCombined | None
    status: VehicleStatus | None
    mode_changes: tuple[ModeChange, ...]
    arm_times: tuple[float, ...]
    disarm_times: tuple[float, ...]
    armed_at_start: bool | None
    messages: tuple[LogMessage, ...]
    info: dict[str, Any]
    parameters: dict[str, Any]
    changed_parameters: tuple[tuple[float, str, Any], ...]
    topics: tuple[tuple[str, int, int], ...]
    formats: tuple[str, ...]
    extra: dict[tuple[str, int], TopicSeries] = field(default_factory=dict)
    partial: bool = False
    notes: tuple[str, ...] = ()

    @property
    def commander_messages(self) -> tuple[LogMessage, ...]:
        """Logged strings of the commander module (``"[commander] ..."``)."""
        return tuple(m for m in self.messages if m.text.startswith("[commander]"))


# --------------------------------------------------------------------------
# helpers


def nav_state_name(nav_state: int) -> str:
    """Name of a PX4 ``vehicle_status.nav_state`` value (``"UNKNOWN(n)"`` if unknown)."""
    return _NAV_STATE_NAMES.get(int(nav_state), f"UNKNOWN({int(nav_state)})")


def _scan_messages(path: Path) -> list[str]:
    """Walk the message headers; report a cut or an invalid header (cheap)."""
    problems: list[str] = []
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size <= 16:
            return problems
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            off = 16
            while off + 3 <= size:
                msg_size = mm[off] | (mm[off + 1] << 8)
                msg_type = mm[off + 2]
                if msg_type not in _MSG_TYPES or msg_size == 0:
                    problems.append(
                        f"invalid message header at byte {off} (type {msg_type}, size {msg_size}): "
                        "file corrupted; pyulog resynchronised where it could"
                    )
                    return problems
                if off + 3 + msg_size > size:
                    problems.append(
                        f"file ends inside the message at byte {off} ({size} B): truncated"
                    )
                    return problems
                off += 3 + msg_size
            if off != size:
                problems.append(
                    f"file ends inside the message header at byte {off} ({size} B): truncated"
                )
    return problems


def _times(data: Mapping[str, np.ndarray], start_us: int) -> np.ndarray:
    return (data["timestamp"].astype(np.float64) - float(start_us)) * 1e-6


def _col(data: Mapping[str, np.ndarray], *names: str) -> np.ndarray | None:
    for name in names:
        if name in data:
            return np.asarray(data[name], dtype=np.float64)
    return None


def _vec(data: Mapping[str, np.ndarray], base: str, n: int) -> np.ndarray | None:
    keys = [f"{base}[{i}]" for i in range(n)]
    if all(k in data for k in keys):
        return np.column_stack([np.asarray(data[k], dtype=np.float64) for k in keys])
    return None


def _need(topic: str, data: Mapping[str, np.ndarray], *names: str) -> list[np.ndarray]:
    out = []
    for name in names:
        if name not in data:
            raise _FieldMissing(f"{topic}: field {name!r} not in log")
        out.append(np.asarray(data[name], dtype=np.float64))
    return out


class _FieldMissing(Exception):
    """A topic lacks a field we need (internal)."""


def _thrust_body(topic: str, data: Mapping[str, np.ndarray], n: int, notes: list[str]) -> np.ndarray:
    tb = _vec(data, "thrust_body", 3)
    if tb is not None:
        return tb
    scalar = _col(data, "thrust")
    if scalar is not None:
        return np.column_stack([np.zeros(n), np.zeros(n), -scalar])
    notes.append(f"{topic}: no thrust_body[3] or thrust field; thrust set to NaN")
    return np.full((n, 3), np.nan)


# --------------------------------------------------------------------------
# per-topic extraction


def _local_position(d, start):
    x, y, z, vx, vy, vz = _need("vehicle_local_position", d, "x", "y", "z", "vx", "vy", "vz")
    return LocalPosition(_times(d, start), x, y, z, vx, vy, vz)


def _position_setpoint(d, start, name, notes):
    t = _times(d, start)
    n = len(t)
    nan = np.full(n, np.nan)
    pos = _vec(d, "position", 3)
    vel = _vec(d, "velocity", 3)
    if pos is not None:
        x, y, z = pos.T
    else:
        x, y, z = _need(name, d, "x", "y", "z")
    if vel is not None:
        vx, vy, vz = vel.T
    else:
        vx, vy, vz = (_col(d, k) for k in ("vx", "vy", "vz"))
        if vx is None or vy is None or vz is None:
            notes.append(f"{name}: no velocity setpoint fields; velocity set to NaN")
            vx, vy, vz = nan, nan.copy(), nan.copy()
    yaw = _col(d, "yaw")
    if yaw is None:
        notes.append(f"{name}: no yaw field; yaw set to NaN")
        yaw = nan.copy()
    return PositionSetpoint(t, x, y, z, vx, vy, vz, yaw, name)


def _attitude(d, start, name):
    t = _times(d, start)
    q = _vec(d, "q", 4)
    if q is not None:
        roll, pitch, yaw = quats_to_euler(q)
        return Attitude(t, q, roll, pitch, yaw, name)
    roll, pitch, yaw = _need(name, d, "roll", "pitch", "yaw")
    return Attitude(t, np.full((len(t), 4), np.nan), roll, pitch, yaw, name)


def _attitude_setpoint(d, start, notes):
    name = "vehicle_attitude_setpoint"
    t = _times(d, start)
    n = len(t)
    q_d = _vec(d, "q_d", 4)
    body = [_col(d, k) for k in ("roll_body", "pitch_body", "yaw_body")]
    have_body = all(b is not None for b in body)
    if q_d is None and not have_body:
        raise _FieldMissing(f"{name}: neither q_d[4] nor roll_body/pitch_body/yaw_body in log")
    if q_d is not None:
        with np.errstate(all="ignore"):
            valid = np.abs(np.linalg.norm(q_d, axis=1) - 1.0) < 1e-3
        if "q_d_valid" in d:
            valid &= np.asarray(d["q_d_valid"]) != 0
        q_d = np.where(valid[:, None], q_d, np.nan)
        roll, pitch, yaw = quats_to_euler(q_d)
        if have_body:
            roll = np.where(valid, roll, body[0])
            pitch = np.where(valid, pitch, body[1])
            yaw = np.where(valid, yaw, body[2])
    else:
        q_d = np.full((n, 4), np.nan)
        roll, pitch, yaw = body
    return AttitudeSetpoint(t, q_d, roll, pitch, yaw, _thrust_body(name, d, n, notes))


def _rates_setpoint(d, start, notes):
    name = "vehicle_rates_setpoint"
    roll, pitch, yaw = _need(name, d, "roll", "pitch", "yaw")
    t = _times(d, start)
    return RatesSetpoint(t, roll, pitch, yaw, _thrust_body(name, d, len(t), notes))


def _actuator_outputs(d, start, multi_id):
    t = _times(d, start)
    cols = []
    while f"output[{len(cols)}]" in d:
        cols.append(np.asarray(d[f"output[{len(cols)}]"], dtype=np.float64))
    if not cols:
        raise _FieldMissing("actuator_outputs: no output[i] fields in log")
    nout = _col(d, "noutputs")
    if nout is None:
        nout = np.full(len(t), float(len(cols)))
    return ActuatorOutputs(t, np.column_stack(cols), nout, multi_id)


def _sensor_combined(d, start):
    name = "sensor_combined"
    gyro = _vec(d, "gyro_rad", 3)
    if gyro is None:
        gyro = _vec(d, "gyro_rad_s", 3)
    accel = _vec(d, "accelerometer_m_s2", 3)
    if gyro is None or accel is None:
        raise _FieldMissing(f"{name}: no gyro_rad[3]/accelerometer_m_s2[3] fields in log")
    return SensorCombined(_times(d, start), gyro, accel)


def _status(d, start):
    name = "vehicle_status"
    if "arming_state" not in d or "nav_state" not in d:
        raise _FieldMissing(f"{name}: no arming_state/nav_state fields in log")
    arming = np.asarray(d["arming_state"]).astype(np.int64)
    nav = np.asarray(d["nav_state"]).astype(np.int64)
    return VehicleStatus(_times(d, start), arming, nav, arming == ARMING_STATE_ARMED)


def _events(status: VehicleStatus | None):
    if status is None or len(status.t) == 0:
        return (), (), (), None
    t, nav, armed = status.t, status.nav_state, status.armed
    changes = [ModeChange(float(t[0]), int(nav[0]), nav_state_name(nav[0]))]
    for i in np.flatnonzero(nav[1:] != nav[:-1]) + 1:
        changes.append(ModeChange(float(t[i]), int(nav[i]), nav_state_name(nav[i])))
    edges = np.flatnonzero(armed[1:] != armed[:-1]) + 1
    arm = tuple(float(t[i]) for i in edges if armed[i])
    disarm = tuple(float(t[i]) for i in edges if not armed[i])
    return tuple(changes), arm, disarm, bool(armed[0])


def _messages(ulog, start):
    out = []
    for m in ulog.logged_messages:
        out.append(_log_message(m, start, None))
    for tag, msgs in ulog.logged_messages_tagged.items():
        for m in msgs:
            out.append(_log_message(m, start, int(tag)))
    out.sort(key=lambda m: m.timestamp_us)
    return tuple(out)


def _log_message(m, start, tag):
    level = int(m.log_level)
    if ord("0") <= level <= ord("7"):
        level -= ord("0")
    name = _LEVEL_NAMES[level] if 0 <= level <= 7 else "UNKNOWN"
    ts = int(m.timestamp)
    return LogMessage((ts - start) * 1e-6, ts, level, name, clean_text(str(m.message)), tag)



# --------------------------------------------------------------------------
# entry point


def load_flight(path: str | os.PathLike, extra_topics: Iterable[str] = ()) -> Flight:
    """Read a ULog file into a :class:`Flight`.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.ulg`` file (PX4, or written by :class:`ULogWriter`).
    extra_topics : iterable of str, optional
        Further topic names to read raw into ``Flight.extra`` (all instances).

    Returns
    -------
    Flight
        The flight; ``partial`` and ``notes`` tell what could not be read.

    Raises
    ------
    ULogReadError
        If the file cannot be opened or is not a readable ULog file (no valid
        header, unsupported incompatible flags, no message definitions). No
        other exception type is raised for bad input.
    """
    path = Path(path)
    extra_topics = tuple(extra_topics)
    try:
        return _load(path, extra_topics)
    except ULogReadError:
        raise
    except RecursionError:
        raise ULogReadError(path, "corrupted message formats (circular nested types)") from None
    except MemoryError:
        raise ULogReadError(path, "not enough memory to read the file") from None
    except Exception as e:  # noqa: BLE001 - the contract is: ULogReadError only
        raise ULogReadError(path, f"cannot read ULog: {type(e).__name__}: {e}") from e


def _load(path: Path, extra_topics: tuple[str, ...]) -> Flight:
    try:
        size = path.stat().st_size
    except OSError as e:
        raise ULogReadError(path, e.strerror or str(e)) from None
    if not path.is_file():
        raise ULogReadError(path, "not a regular file")
    if size < 16:
        raise ULogReadError(path, f"not a ULog file: {size} B, shorter than the 16 B header")

    notes: list[str] = []
    partial = False
    printed = io.StringIO()
    wanted = list(dict.fromkeys(FLIGHT_TOPICS + extra_topics))
    try:
        with contextlib.redirect_stdout(printed):
            ulog = ULog(str(path), wanted, disable_str_exceptions=True)
    except ULogException as e:
        raise ULogReadError(path, f"not a readable ULog file: {e}") from None
    except OSError as e:
        raise ULogReadError(path, e.strerror or str(e)) from None
    except UnicodeDecodeError as e:
        raise ULogReadError(path, f"corrupted text in the log: {e}") from None
    except (ValueError, KeyError, IndexError, TypeError, struct.error, OverflowError) as e:
        raise ULogReadError(path, f"corrupted ULog ({type(e).__name__}: {e})") from None
    missing_ids: list[str] = []
    for line in dict.fromkeys(printed.getvalue().splitlines()):
        m = _NO_SUBSCRIPTION.search(line)
        if m:
            missing_ids.append(m.group(1))
        elif line.strip():
            notes.append(f"pyulog: {line.strip()}")
    if missing_ids:
        notes.append(
            "pyulog: data for message ids without a subscription were skipped: "
            + ", ".join(missing_ids)
        )

    if not ulog.message_formats:
        raise ULogReadError(
            path, "no message formats: file truncated or corrupted in the definitions section"
        )
    if ulog.file_corruption:
        partial = True
        notes.append("pyulog detected corrupted messages; they were skipped")
    try:
        problems = _scan_messages(path)
    except (OSError, ValueError) as e:
        problems = [f"could not scan message headers: {e}"]
    if problems:
        partial = True
        notes.extend(problems)

    start = int(ulog.start_timestamp)
    datasets: dict[tuple[str, int], Any] = {}
    for ds in ulog.data_list:
        datasets[(ds.name, int(ds.multi_id))] = ds.data

    absent = " not in log" if not partial else " not found (the file is damaged; it may have been lost)"

    def first(*names: str):
        for name in names:
            d = datasets.get((name, 0))
            if d is not None and len(d.get("timestamp", ())) > 0:
                return name, d
        return None, None

    def read(what: str, fn):
        nonlocal partial
        try:
            with np.errstate(all="ignore"):
                return fn()
        except _FieldMissing as e:
            partial = True
            notes.append(f"{what}: {e}")
        except Exception as e:  # noqa: BLE001 - corrupted content must not escape
            partial = True
            notes.append(f"{what}: could not be read ({type(e).__name__}: {e})")
        return None

    name, d = first("vehicle_local_position")
    local_position = read("local position", lambda: _local_position(d, start)) if d else None
    if d is None:
        notes.append("local position: vehicle_local_position" + absent)

    name, d = first("vehicle_local_position_setpoint", "trajectory_setpoint")
    position_setpoint = (
        read("position setpoint", lambda: _position_setpoint(d, start, name, notes)) if d else None
    )
    if d is None:
        notes.append(
            "position setpoint: vehicle_local_position_setpoint, trajectory_setpoint" + absent
        )

    attitude = None
    for name in ("vehicle_attitude", "control_state"):
        _, d = first(name)
        if d is None:
            continue
        attitude = read(f"attitude ({name})", lambda: _attitude(d, start, name))
        if attitude is not None:
            break
    if attitude is None and not any(first(n)[1] for n in ("vehicle_attitude", "control_state")):
        notes.append("attitude: vehicle_attitude, control_state" + absent)

    _, d = first("vehicle_attitude_setpoint")
    attitude_setpoint = read("attitude setpoint", lambda: _attitude_setpoint(d, start, notes)) if d else None
    if d is None:
        notes.append("attitude setpoint: vehicle_attitude_setpoint" + absent)

    _, d = first("vehicle_rates_setpoint")
    rates_setpoint = read("rates setpoint", lambda: _rates_setpoint(d, start, notes)) if d else None
    if d is None:
        notes.append("rates setpoint: vehicle_rates_setpoint" + absent)

    actuator_outputs: dict[int, ActuatorOutputs] = {}
    for (n_, mid), dd in sorted(datasets.items()):
        if n_ == "actuator_outputs" and len(dd.get("timestamp", ())) > 0:
            ao = read(f"actuator_outputs[{mid}]", lambda: _actuator_outputs(dd, start, mid))
            if ao is not None:
                actuator_outputs[mid] = ao
    if not any(n_ == "actuator_outputs" for n_, _ in datasets):
        notes.append("actuator outputs: actuator_outputs" + absent)

    _, d = first("sensor_combined")
    sensor_combined = read("sensor_combined", lambda: _sensor_combined(d, start)) if d else None
    if d is None:
        notes.append("sensors: sensor_combined" + absent)

    _, d = first("vehicle_status")
    status = read("vehicle_status", lambda: _status(d, start)) if d else None
    if d is None:
        notes.append("status: vehicle_status" + absent + " (no arming or mode changes)")
    events = read("arming/mode events", lambda: _events(status))
    mode_changes, arm_times, disarm_times, armed_at_start = events or ((), (), (), None)

    messages = read("logged messages", lambda: _messages(ulog, start)) or ()

    extra: dict[tuple[str, int], TopicSeries] = {}
    for (n_, mid), dd in sorted(datasets.items()):
        if n_ in extra_topics and "timestamp" in dd:
            ts = read(
                f"{n_}[{mid}]",
                lambda: TopicSeries(
                    n_, mid, _times(dd, start), {k: v for k, v in dd.items() if k != "timestamp"}
                ),
            )
            if ts is not None:
                extra[(n_, mid)] = ts
    for n_ in extra_topics:
        if not any(k[0] == n_ for k in extra):
            notes.append(f"extra topic: {n_}" + absent)

    series_t = [
        s.t
        for s in (local_position, position_setpoint, attitude, attitude_setpoint, rates_setpoint,
                  sensor_combined, status, *actuator_outputs.values())
        if s is not None and len(s.t)
    ]
    with np.errstate(all="ignore"):
        ends = [float(np.nanmax(t)) for t in series_t if np.isfinite(t).any()]
    duration = max(ends) if ends else 0.0
    if not math.isfinite(duration):
        duration = 0.0

    try:
        changed = tuple(
            ((int(ts) - start) * 1e-6, str(k), v) for ts, k, v in ulog.changed_parameters
        )
    except Exception as e:  # noqa: BLE001
        partial = True
        notes.append(f"changed parameters: could not be read ({type(e).__name__})")
        changed = ()

    return Flight(
        path=str(path),
        start_timestamp_us=start,
        duration=duration,
        local_position=local_position,
        position_setpoint=position_setpoint,
        attitude=attitude,
        attitude_setpoint=attitude_setpoint,
        rates_setpoint=rates_setpoint,
        actuator_outputs=actuator_outputs,
        sensor_combined=sensor_combined,
        status=status,
        mode_changes=mode_changes,
        arm_times=arm_times,
        disarm_times=disarm_times,
        armed_at_start=armed_at_start,
        messages=messages,
        info=dict(ulog.msg_info_dict),
        parameters=dict(ulog.initial_parameters),
        changed_parameters=changed,
        topics=tuple((ds.name, int(ds.multi_id), len(ds.data["timestamp"])) for ds in ulog.data_list
                     if "timestamp" in ds.data),
        formats=tuple(sorted(ulog.message_formats)),
        extra=extra,
        partial=partial,
        notes=tuple(notes),
    )

"""The fake vehicle's parameters: which it has (:func:`param_specs`) and the PARAM_* protocol.

:func:`param_specs` is the list PX4 would serve for this vehicle: the commander's and position /
attitude controllers' parameters the fake acts on, the simulated vehicle's ``SIM_*`` (Table 5,
Table 1's noise, injected disturbances and wind), a PX4 airframe's logged parameters, and every
other parameter of a PX4 SIH SITL (stored and returned), each with its valid range.
:class:`ParamProtocol` serves them: PARAM_REQUEST_LIST / _READ, PARAM_SET (refused outside the
range: the value kept is echoed) and NAMED_VALUE_FLOAT for the ``SIM_DIST_*`` / ``SIM_WIND_*``
injections; what a new value does to the vehicle is the vehicle's ``set_param``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Callable

from px4_smc.control.px4_attitude import Px4AttitudeLaw
from px4_smc.control.px4_position import Px4PositionParams

from .params import INT32, REAL32, ParamSpec, ParamTable, decode_value, encode_value
from .px4_defaults import BOUNDS, load_px4_params

__all__ = ["param_specs", "ParamProtocol"]


def param_specs(cfg, hover: float, att=None, airframe=None) -> list[ParamSpec]:
    """The vehicle's parameters, in PARAM_VALUE order.

    Parameters
    ----------
    cfg : Config
        The plant (``SIM_*``) and sensors (``SIM_*_N``).
    hover : float
        MPC_THR_HOVER (0..1): the plant's hover thrust.
    att : Px4AttitudeParams, optional
        The attitude / rate gains the vehicle flies (default PX4's).
    airframe : Px4Airframe, optional
        Its logged parameters replace the defaults and are added.
    """
    pos = Px4PositionParams()
    v, s = cfg.plant, cfg.sensors  # SIM_*: the simulated vehicle
    specs = [
        ParamSpec("COM_OF_LOSS_T", 1.0, REAL32, "s", "offboard setpoint timeout"),
        ParamSpec("COM_OBL_RC_ACT", 0, INT32, "-", "offboard loss action: 0 Position, 1 Altitude, 2 Manual, "
                  "3 Return, 4 Land, 5 Hold"),
        ParamSpec("COM_DISARM_PRFLT", 10.0, REAL32, "s", "auto-disarm if armed on the ground without takeoff"),
        ParamSpec("COM_DISARM_LAND", 2.0, REAL32, "s", "auto-disarm after landing"),
        ParamSpec("MIS_TAKEOFF_ALT", 2.5, REAL32, "m", "takeoff altitude"),
        ParamSpec("MPC_LAND_SPEED", 0.7, REAL32, "m/s", "landing descent rate"),
        ParamSpec("MPC_THR_HOVER", hover, REAL32, "-", "hover thrust (the vehicle's, as PX4's estimator learns)"),
    ]
    for name in ("MPC_XY_P", "MPC_Z_P", "MPC_XY_VEL_P_ACC", "MPC_XY_VEL_I_ACC", "MPC_XY_VEL_D_ACC",
                 "MPC_Z_VEL_P_ACC", "MPC_Z_VEL_I_ACC", "MPC_Z_VEL_D_ACC", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP",
                 "MPC_Z_VEL_MAX_DN", "MPC_TILTMAX_AIR", "MPC_THR_MIN", "MPC_THR_MAX"):
        specs.append(ParamSpec(name, getattr(pos, name), REAL32, "", "PX4 position control"))
    att = att if att is not None else Px4AttitudeLaw().params
    for name in ("MC_ROLL_P", "MC_PITCH_P", "MC_YAW_P", "MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D",
                 "MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D", "MC_YAWRATE_P", "MC_YAWRATE_I",
                 "MC_YAWRATE_D"):
        specs.append(ParamSpec(name, getattr(att, name), REAL32, "", "PX4 attitude / rate control"))
    specs += [
        ParamSpec("SIM_MASS", v.mass, REAL32, "kg", "vehicle mass (Table 5)"),
        ParamSpec("SIM_JX", v.Jx, REAL32, "kg m^2", "roll inertia"),
        ParamSpec("SIM_JY", v.Jy, REAL32, "kg m^2", "pitch inertia"),
        ParamSpec("SIM_JZ", v.Jz, REAL32, "kg m^2", "yaw inertia"),
        ParamSpec("SIM_K1", v.K1, REAL32, "N/(m/s)^2", "translational drag"),
        ParamSpec("SIM_T_MAX", v.T_max, REAL32, "N", "full thrust of one motor"),
        ParamSpec("SIM_ACC_N", s.accel_noise, REAL32, "m/s^2", "accelerometer noise (Table 1)"),
        ParamSpec("SIM_GYO_N", s.gyro_noise, REAL32, "rad/s", "gyro noise"),
        ParamSpec("SIM_MAG_N", s.mag_noise, REAL32, "Gauss", "magnetometer noise"),
        ParamSpec("SIM_PRS_N", s.baro_noise, REAL32, "m", "barometer noise"),
    ]
    for axis in ("FX", "FY", "FZ"):
        specs.append(ParamSpec(f"SIM_DIST_{axis}", 0.0, REAL32, "m/s^2", "injected force disturbance, NED"))
    for axis in ("TX", "TY", "TZ"):
        specs.append(ParamSpec(f"SIM_DIST_{axis}", 0.0, REAL32, "rad/s^2", "injected torque disturbance, body"))
    for axis in ("N", "E", "D"):
        specs.append(ParamSpec(f"SIM_WIND_{axis}", 0.0, REAL32, "m/s", "injected wind, NED"))
    if airframe is not None:
        # a PX4 airframe reports PX4's parameters as its log holds them (MPC_THR_HOVER 0.5, not the
        # plant's m g / (4 T_max)), and every other logged parameter with PX4's type
        px4 = airframe.px4
        specs = [replace(s, default=px4[s.name]) if s.name in px4 else s for s in specs]
        have = {s.name for s in specs}
        specs += [ParamSpec(n, int(v) if n in airframe.int_params else v,
                            INT32 if n in airframe.int_params else REAL32, "", f"PX4 parameter ({airframe.name})")
                  for n, v in px4.items() if n not in have and len(n) <= 16]
    specs = [replace(s, min=lo, max=hi) for s in specs for lo, hi in (_param_bounds(s),)]
    # every other parameter a PX4 SIH SITL reports (names, types, defaults as data): a law field the
    # fake has reports the law's value (what it flies with), the rest PX4's default, stored and returned
    have = {s.name for s in specs}
    law = {f: getattr(obj, f) for obj in (pos, att) for f in obj.__dataclass_fields__}
    for n, is_int, value in load_px4_params():
        if n in have:
            continue
        lo, hi = BOUNDS.get(n, _INT32_RANGE if is_int else (float("-inf"), float("inf")))
        specs.append(ParamSpec(n, law.get(n, value), INT32 if is_int else REAL32, "", "PX4 parameter (SIH default)",
                               lo, hi))
    return specs


#: Valid ranges (PX4's metadata where it has one); the rest by rule in _param_bounds.
_BOUNDS = {"COM_OF_LOSS_T": (0.0, 60.0), "COM_OBL_RC_ACT": (0, 5), "COM_DISARM_PRFLT": (-1.0, 20.0),
           "COM_DISARM_LAND": (-1.0, 20.0), "MIS_TAKEOFF_ALT": (0.0, 80.0), "MPC_LAND_SPEED": (0.1, 10.0),
           "MPC_THR_HOVER": (0.05, 0.95), "MPC_TILTMAX_AIR": (1.0, 89.0), "MPC_THR_MIN": (0.0, 1.0),
           "MPC_THR_MAX": (0.0, 1.0)}


def _param_bounds(spec: ParamSpec) -> tuple[float, float]:
    name, v = spec.name, float(spec.default)
    if name in _BOUNDS:
        return _BOUNDS[name]
    if name.startswith(("SIM_DIST_F", "SIM_DIST_T")):
        return (-100.0, 100.0)  # m/s^2, rad/s^2
    if name.startswith("SIM_WIND_"):
        return (-60.0, 60.0)  # m/s
    if name in ("SIM_MASS", "SIM_JX", "SIM_JY", "SIM_JZ", "SIM_T_MAX"):
        return (v / 10.0, v * 10.0)
    if name.startswith(("MPC_", "MC_", "SIM_")):  # gains, speeds, drag, noise: non-negative, within 10x
        return (0.0, max(10.0 * abs(v), 1.0))
    return _INT32_RANGE if spec.type == INT32 else (float("-inf"), float("inf"))


#: An INT32 parameter's values (3.4e38 written to one could not be encoded in its PARAM_VALUE echo).
_INT32_RANGE = (-(2**31), 2**31 - 1)


class ParamProtocol:
    """PX4's parameter micro-service over one :class:`~sitl.params.ParamTable`.

    Parameters
    ----------
    params : ParamTable
    mav : pymavlink MAVLink
        The encoder (PARAM_VALUE).
    send : callable
        ``send(msg, link)``; ``link`` None: every link.
    apply : callable
        ``apply(name, value)``: set and apply an accepted value (the vehicle's ``set_param``).
    """

    def __init__(self, params: ParamTable, mav, send: Callable[[Any, str | None], None],
                 apply: Callable[[str, float], None]) -> None:
        self.params, self.mav, self._send, self._apply = params, mav, send, apply
        #: PARAM_SET / NAMED_VALUE_FLOAT writes refused (outside a parameter's range).
        self.rejected = 0

    def value_message(self, name: str):
        """The PARAM_VALUE of one parameter."""
        spec = self.params.specs[name]
        return self.mav.param_value_encode(name.encode(), encode_value(self.params[name], spec.type), spec.type,
                                           len(self.params), self.params.index(name))

    def on_request_list(self, msg, link) -> None:
        for i in range(len(self.params)):
            self._send(self.value_message(self.params.names[i]), link)

    def on_request_read(self, msg, link) -> None:
        name = msg.param_id if msg.param_index < 0 else (
            self.params.names[msg.param_index] if msg.param_index < len(self.params) else None)
        if name in self.params:
            self._send(self.value_message(name), link)

    def on_set(self, msg, link) -> None:
        name = msg.param_id
        if name not in self.params:
            return
        ptype = self.params.specs[name].type
        raw = decode_value(msg.param_value, ptype if msg.param_type == ptype else REAL32)
        if not self.params.in_range(name, raw):
            self.rejected += 1
            self._send(self.value_message(name), link)  # the value it keeps: the write did not take
            return
        self._apply(name, raw)
        self._send(self.value_message(name), None)

    def on_named_value_float(self, msg, link) -> None:
        name = "SIM_" + msg.name
        if name.startswith(("SIM_DIST_", "SIM_WIND_")) and name in self.params:
            if not self.params.in_range(name, msg.value):
                self.rejected += 1
                return
            self._apply(name, msg.value)

"""The fake vehicle without sockets: plant, sensors, estimator, modes, commands, streams.

:class:`VehicleCore` is driven by two calls and drained through one list:

* :meth:`VehicleCore.handle` ``(msg, link)`` - one received pymavlink message;
* :meth:`VehicleCore.advance` ``(n)`` - ``n`` physics steps (1 kHz by default);
* :attr:`VehicleCore.outbox` - ``(message, link or None)`` pairs to send, ``None``
  meaning every link; the asyncio endpoint (:mod:`sitl.vehicle`) sends and clears it.

Two physics paths give the same flight (``tests/sitl/test_physics.py``: within 1e-9
noise-free): ``physics="compiled"`` (default) advances the plant in chunks of held
motors between events (control steps, sensor samples, stream and log times) with
the numba-compiled kernels of :mod:`sitl.physics`, and runs the inner loop on its
compiled kernel; ``physics="reference"`` steps the readable API
(:func:`~px4_smc.model.dynamics.rk4_step`, the laws' ``step``) once per physics step.

One sensor suite: the estimator's (:mod:`sitl.estimation`). HIGHRES_IMU,
SCALED_PRESSURE, GPS_RAW_INT and the log's sensor_combined carry the newest
samples it produced (``EstimationChain.latest``), i.e. what the estimator fused.

Time is simulation time only: ``t_us = k * dt_us`` after ``k`` physics steps; every
MAVLink timestamp is taken from it. Nothing here reads a clock, so tests drive it
step by step and a lockstep run is deterministic.

PX4 behaviour reproduced (PX4 main, early 2025; see docs/paper-deviations.md,
"Fake vehicle"): boot in HOLD disarmed; arming in HOLD / POSCTL on the ground
accepted; OFFBOARD selectable while disarmed without setpoints, but arming in
OFFBOARD without a live stream, or switching an armed vehicle to OFFBOARD without
one, is refused with MAV_RESULT_TEMPORARILY_REJECTED; a stream is live while the
last setpoint is younger than COM_OF_LOSS_T; when it stops, the vehicle leaves
OFFBOARD after COM_OF_LOSS_T for the mode of COM_OBL_RC_ACT (Position) and says
so in a STATUSTEXT; armed on the ground without taking off it disarms after
COM_DISARM_PRFLT, after a landing after COM_DISARM_LAND.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.config import build, load_config, read_yaml
from px4_smc.control.base import AttitudeTarget
from px4_smc.control.px4_attitude import Px4AttitudeLaw, Px4AttitudeState, airframe_attitude_params
from px4_smc.control.px4_position import Px4PositionLaw, Px4PositionParams, Px4Trajectory
from px4_smc.control.smc import SmcAttitudeLaw, SmcGains
from px4_smc.frames import euler_to_quat, quat_to_euler
from px4_smc.gains import gain_path
from px4_smc.model.dynamics import initial_state, pack_vehicle
from px4_smc.model.ground import apply_ground
from px4_smc.model.mixer import hover_tau_thrust, motors_from_virtual, pwm_from_virtual
from px4_smc.model.px4_airframe import Px4Airframe, load_airframe
from px4_smc.model.sensors import TIME_TOL, SensorSuite, ned_to_geodetic
from px4_smc.model.wind import WindModel, gust_step
from px4_smc.sim.step import advance_held, is_diverged, reference_step
from px4_smc.sim.timing import Timing

from . import modes
from .estimation import Ekf2PositionError, TruthEstimator, make_estimator
from .params import INT32, REAL32, ParamSpec, ParamTable, decode_value, encode_value
from .px4_defaults import BOUNDS, load_px4_params

__all__ = ["VehicleCore", "QuatTarget", "STREAM_RATES_ONBOARD", "STREAM_RATES_GCS", "MAV_RESULT"]

MAV_RESULT = {"ACCEPTED": 0, "TEMPORARILY_REJECTED": 1, "DENIED": 2, "UNSUPPORTED": 3, "FAILED": 4}
_ACC, _TEMP, _DENIED, _UNSUP, _FAILED = 0, 1, 2, 3, 4

#: Default stream rates (Hz) of PX4 SITL's onboard link (port 14540), as measured (issue 6).
STREAM_RATES_ONBOARD = {
    "HEARTBEAT": 1.0, "ATTITUDE": 96.0, "ATTITUDE_QUATERNION": 48.0, "HIGHRES_IMU": 48.0,
    "GLOBAL_POSITION_INT": 48.0, "LOCAL_POSITION_NED": 29.0, "ODOMETRY": 29.0, "ALTITUDE": 10.0,
    "ATTITUDE_TARGET": 10.0, "SERVO_OUTPUT_RAW": 10.0, "TIMESYNC": 10.0, "GPS_RAW_INT": 7.5,
    "SYS_STATUS": 5.0, "EXTENDED_SYS_STATE": 5.0, "SCALED_PRESSURE": 5.0, "HOME_POSITION": 0.5,
    "SYSTEM_TIME": 1.0, "DEBUG_VECT": 10.0, "MISSION_CURRENT": 1.0,
}
#: A ground-station link (port 14550), lower rates as PX4's "normal" mode.
STREAM_RATES_GCS = {
    "HEARTBEAT": 1.0, "ATTITUDE": 20.0, "ATTITUDE_QUATERNION": 10.0, "GLOBAL_POSITION_INT": 5.0,
    "LOCAL_POSITION_NED": 5.0, "ALTITUDE": 1.0, "GPS_RAW_INT": 1.0, "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0, "HOME_POSITION": 0.5, "SYSTEM_TIME": 1.0, "TIMESYNC": 1.0,
    "DEBUG_VECT": 1.0, "MISSION_CURRENT": 1.0, "VFR_HUD": 4.0,
}

_COMMANDS = mavlink
_FORCE_ARM = 21196
#: Attitude-target type_mask bits as PX4's mavlink_receiver reads them.
_ATT_IGN_ROLL_RATE, _ATT_IGN_PITCH_RATE, _ATT_IGN_YAW_RATE = 1, 2, 4
_ATT_THRUST_BODY_SET, _ATT_IGN_THROTTLE, _ATT_IGN_ATTITUDE = 32, 64, 128
#: Position-target type_mask bits.
_POS_IGN = (1, 2, 4)
_VEL_IGN = (8, 16, 32)
_ACC_IGN = (64, 128, 256)
_YAW_IGN, _YAWRATE_IGN = 1024, 2048
#: Body-rate setpoints are clipped to this (rad/s; PX4's MC_*RATE_MAX are 220-200 deg/s, below it).
_RATE_MAX = 10.0
#: Largest position (m) and velocity / acceleration (m/s, m/s^2) a position setpoint may carry.
_POS_MAX, _VEL_ACC_MAX = 1e5, 1e3
#: The scripted epoch of SYSTEM_TIME (2025-01-01T00:00:00Z, us): deterministic, not the wall clock.
_EPOCH_US = 1735689600 * 1_000_000
#: A command equal to the previous one from the same sender within this time (us) is a resent copy;
#: a TEMPORARILY_REJECTED command is always evaluated again ("try again later").
DUPLICATE_WINDOW_US = 3_000_000
_OBL_ACTION = {0: "POSCTL", 1: "ALTCTL", 2: "POSCTL", 3: "RTL", 4: "LAND", 5: "HOLD"}
#: The telemetry that carries the sensors' samples (HIGHRES_IMU: IMU, magnetometer, barometer).
SENSOR_STREAMS = ("HIGHRES_IMU", "SCALED_PRESSURE", "GPS_RAW_INT")
_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False
_SENSORS = (1 | 2 | 4 | 8 | 32 | 0x8000 | 0x200000 | 0x10000000)  # gyro acc mag baro gps motors ahrs prearm


@dataclass(frozen=True)
class QuatTarget(AttitudeTarget):
    """An AttitudeTarget that also carries the setpoint quaternion (w, x, y, z) as received."""

    quaternion: tuple[float, float, float, float] | None = None


def _param_specs(cfg, hover: float, att=None, airframe=None) -> list[ParamSpec]:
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


class _Link:
    """Per-link stream schedule (interval and next due time, us)."""

    def __init__(self, rates: dict[str, float], t_us: int):
        self.defaults = {k: _interval(v) for k, v in rates.items()}
        self.interval = dict(self.defaults)
        self.next_due = {k: t_us for k in self.interval}


def _interval(rate_hz: float) -> int:
    return int(round(1e6 / rate_hz)) if rate_hz > 0 else -1


class VehicleCore:
    """A PX4-like multicopter on the paper's plant (no I/O).

    Parameters
    ----------
    cfg : Config, optional
        Tables 1-5 and the simulation section (default: the shipped configs/).
    inner : {"px4", "smc"}
        Onboard attitude loop for attitude setpoints: PX4's attitude P + rate PID
        with PX4's defaults, or the paper's SMC attitude law with its torque DOBs.
    scenario : Scenario, optional
        Wind and force / torque disturbance profiles; their clock starts when the
        vehicle first enters OFFBOARD armed.
    seed : int, optional
        Sensor-noise and gust seed (default ``cfg.simulation.seed``).
    smc_gains : SmcGains, optional
        For ``inner="smc"`` (default: configs/gains/smc_paper.yaml).
    log_dir : path-like, optional
        Write one ULog per flight there.
    links : dict, optional
        Link name -> stream-rate table; default one link ``"onboard"``.
    physics : {"compiled", "reference"}
        The compiled path of :mod:`sitl.physics` (default) or the readable reference
        path (see the module docstring); the same flight either way.
    airframe : str or Px4Airframe, optional
        A PX4 SITL airframe (:mod:`px4_smc.model.px4_airframe`, e.g. ``"sih_quadx"``): its
        vehicle replaces ``cfg.vehicle``, PX4's logged parameters drive the ``px4`` inner loop
        (unclipped normalised torques), PX4's allocation for its rotor geometry, its rotor lag
        and linear drag. Default: the paper's plant and mixer.
    local_offset : sequence of 3 float
        The local frame's position of the vehicle at rest (NED, m), added to the reported position.
    ekf_position_error : PositionErrorModel, optional
        PX4 EKF2's horizontal position error to put into the estimate the vehicle reports and its
        PX4-like position controller flies on (:class:`sitl.estimation.Ekf2PositionError`; the
        jmavsim_iris profile's, fitted on jMAVSim SITL). Default: none.
    """

    def __init__(self, cfg=None, *, inner: str = "px4", scenario=None, seed: int | None = None,
                 smc_gains=None, log_dir=None, links: dict[str, dict[str, float]] | None = None,
                 log_rate: float = 50.0, physics: str = "compiled", airframe=None, local_offset=(0.0, 0.0, 0.0),
                 ekf_position_error=None):
        if physics not in ("compiled", "reference"):
            raise ValueError(f"physics: expected compiled or reference, got {physics!r}")
        cfg = cfg if cfg is not None else load_config()
        if airframe is not None:
            if inner != "px4":
                raise ValueError(f"airframe: flies PX4's inner loop only (--inner px4), got inner {inner!r}")
            airframe = airframe if isinstance(airframe, Px4Airframe) else load_airframe(airframe)
            cfg = airframe.configure(cfg)  # its vehicle, and its simulator's sensors when it names them
        self.airframe = airframe
        self._att_base = airframe_attitude_params(airframe) if airframe is not None else Px4AttitudeLaw().params
        self.physics = physics
        self._fast = physics == "compiled"
        if self._fast:
            from . import physics as _phys

            _phys.warm_up()
            self._phys = _phys
        self.cfg = cfg = cfg if cfg is not None else load_config()
        sim = cfg.simulation
        self.seed = sim.seed if seed is None else int(seed)
        self.timing = Timing.microseconds(sim)  # the stepping core's clock, in whole microseconds
        self.dt_us, self.dt, self.ratio, self.dt_ctrl = (self.timing.dt_us, self.timing.dt, self.timing.ratio,
                                                         self.timing.dt_ctrl)
        self.k = 0
        self.vehicle = cfg.plant  # what flies; an inner SMC law keeps the model (cfg.vehicle)
        self.g = cfg.home.gravity
        self.home = cfg.home
        self.state = initial_state((cfg.home.init_north, cfg.home.init_east, cfg.home.init_down))
        self.origin = self.state[0:3].copy()
        #: Where the estimator's local frame puts the vehicle at rest (NED, m): PX4's EKF2 does not start
        #: its local frame at the vehicle (SIH at rest reads z = -0.35 m); LOCAL_POSITION_NED and ODOMETRY
        #: carry it.
        self.local_offset = np.array([float(v) for v in local_offset])
        if self.local_offset.shape != (3,) or not np.all(np.isfinite(self.local_offset)):
            raise ValueError(f"local_offset: expected 3 finite numbers (m), got {local_offset!r}")
        self.motors = np.zeros(4)
        self.tau = np.array([1.0, 0.0, 0.0, 0.0])
        self.hover = hover_tau_thrust(self.vehicle, self.g) - 1.0
        self.params = ParamTable(_param_specs(cfg, self.hover, self._att_base, airframe))
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.outbox: list[tuple[Any, str | None]] = []
        self.links: dict[str, _Link] = {}
        for name, rates in (links or {"onboard": STREAM_RATES_ONBOARD}).items():
            self.add_link(name, rates)

        # modes and arming
        self.mode = "HOLD"
        self.armed = False
        self.arm_time_us = 0
        self.took_off = False
        self.landed_since_us: int | None = 0
        self.failsafe = False
        self._hold_target: tuple[float, float, float, float] | None = None
        self._hold_idle = True

        # offboard setpoints
        self.setpoint: tuple[str, Any] | None = None
        self.last_sp_us: int | None = None
        self.last_sp_time_boot_ms = -1
        self.setpoints_received = 0
        self.scenario = scenario
        self._scenario_t0_us: int | None = None

        # control laws
        if inner not in ("px4", "smc"):
            raise ValueError(f"inner: expected px4 or smc, got {inner!r}")
        self.inner_name = inner
        self._px4_att = Px4AttitudeLaw(self._att_base)
        if inner == "smc":
            self._inner = SmcAttitudeLaw(smc_gains if smc_gains is not None else _paper_smc_gains(), cfg.vehicle)
            if self._fast:
                self._inner = self._phys.compiled_inner(self._inner)
        else:
            self._inner = self._px4_att
        self._rebuild_position_law()
        self._reset_laws()
        self.target: AttitudeTarget | None = None
        self.rate_sp: tuple[float, float, float] | None = None

        # environment
        self.wind_model = WindModel(cfg.wind, scenario.wind) if scenario is not None else WindModel(cfg.wind)
        self.gust = np.zeros(3)
        self._has_gust = self.wind_model.has_gust
        self._steady_wind = self.wind_model.steady
        self._env_profiles_zero = scenario is not None and not (
            self.wind_model.profile.terms or scenario.disturbances.force.terms or scenario.disturbances.torque.terms)
        self._rng = np.random.default_rng(self.seed)
        self.force_dist = np.zeros(3)
        self.torque_dist = np.zeros(3)
        self.wind = self.wind_model.at(0.0)
        self.extra_force = np.zeros(3)
        self.extra_torque = np.zeros(3)
        self.extra_wind = np.zeros(3)

        # sensors and estimator: one sensor suite, the estimator's
        self.estimator = make_estimator(cfg, self.seed, self.state,
                                        airframe.estimator_overrides if airframe is not None else None)
        self._truth = isinstance(self.estimator, TruthEstimator)
        # PX4 EKF2's position error (a PositionErrorModel, e.g. jMAVSim's): what this vehicle reports and flies on
        self._ekf2_error = (Ekf2PositionError(ekf_position_error)
                            if ekf_position_error is not None and ekf_position_error.active else None)
        self._work = np.zeros(12)
        self._prev = np.zeros(12)
        self._vp_src = None
        self._vp = np.zeros(12)
        self._env = np.zeros(9)
        self.est = self.estimator.estimate(0.0)

        # commands
        self._last_cmd: dict[tuple[int, int, int], tuple[tuple, int, int]] = {}
        self.commands_acted = 0
        self.params_rejected = 0  # PARAM_SET / NAMED_VALUE_FLOAT outside a parameter's range
        self.log_errors = 0  # log writes that failed (logging then stops; the vehicle flies on)
        self.statustexts: list[tuple[int, int, str]] = []
        self.divergences = 0  # physics steps that diverged (the plant restarted at rest, see _on_diverged)
        #: The stepping core's divergence limit (m from the origin): none, a fake vehicle may fly far (a
        #: mission, a replay 1 km up); a state that is not finite has diverged all the same.
        self.divergence_limit = math.inf

        # log
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.log_interval_us = _interval(log_rate)
        self._log = None
        self._next_log_us = 0
        self.flights = 0
        self.log_paths: list[Path] = []

        # the MAVLink micro-services PX4 serves besides commands and parameters (modules of their own)
        self.missions = MissionProtocol(self.mav, self._send, self.say, self._plan_changed,
                                        self._mission_set_current)
        self.navigator = MissionMode(self, self.missions)
        self.log_server = LogServer(self.mav, self._send, self.log_dir, busy=self._busy_log)
        self.ftp = FtpServer(self.mav, self._send, self.log_dir)
        self._recompute_next_due()
        self._update_sensor_sampling()

    # ------------------------------------------------------------------ time
    @property
    def t_us(self) -> int:
        """Simulation time (us since boot)."""
        return self.k * self.dt_us

    @property
    def t(self) -> float:
        """Simulation time (s since boot)."""
        return self.k * self.dt

    @property
    def time_boot_ms(self) -> int:
        """Simulation time as MAVLink's time_boot_ms."""
        return self.t_us // 1000

    # ------------------------------------------------------------------ links
    def add_link(self, name: str, rates: dict[str, float]) -> None:
        """Register a link with its default stream rates (Hz)."""
        self.links[name] = _Link(rates, self.k * self.dt_us)
        self._recompute_next_due()
        self._update_sensor_sampling()

    def _recompute_next_due(self) -> None:
        """Every link's enabled streams (in the links' order) and the earliest time one is due (us).

        Called whenever an interval changes; :meth:`_streams` then walks only the enabled streams.
        """
        self._enabled = [(lname, ln, [name for name, iv in ln.interval.items() if iv > 0])
                         for lname, ln in self.links.items()]
        self._refresh_next_due()

    def _refresh_next_due(self) -> None:
        nd = [ln.next_due[name] for _, ln, names in self._enabled for name in names]
        self._next_due = min(nd) if nd else 1 << 62

    def _update_sensor_sampling(self) -> None:
        """With the truth estimator, sample the sensors only while a stream or the log reads them.

        Nothing else uses the samples then (the estimate is the true state), and they were a
        third of a lockstep frame's time in ``px4-smc fly``, which stops those streams. The
        suite keeps its own noise generators, so the flight is the same either way; the samples
        a stream turned on later carries are fresh ones from then on (missed sample times are
        skipped, the bias walk spans the gap).
        """
        estimator = getattr(self, "estimator", None)
        if not isinstance(estimator, TruthEstimator):
            return
        estimator.sample_sensors = self.log_dir is not None or any(
            ln.interval.get(name, 0) > 0 for ln in self.links.values() for name in SENSOR_STREAMS)

    # ---------------------------------------------------------- control API
    def set_disturbance(self, force=None, torque=None, wind=None) -> None:
        """Inject disturbances on top of the scenario's (the Python control API).

        Parameters
        ----------
        force : sequence of 3 float, optional
            Acceleration disturbance, NED (m/s^2).
        torque : sequence of 3 float, optional
            Angular-acceleration disturbance, body FRD (rad/s^2).
        wind : sequence of 3 float, optional
            Wind, NED (m/s).
        """
        for arr, val, names in ((self.extra_force, force, ("SIM_DIST_FX", "SIM_DIST_FY", "SIM_DIST_FZ")),
                                (self.extra_torque, torque, ("SIM_DIST_TX", "SIM_DIST_TY", "SIM_DIST_TZ")),
                                (self.extra_wind, wind, ("SIM_WIND_N", "SIM_WIND_E", "SIM_WIND_D"))):
            if val is not None:
                arr[:] = [float(x) for x in val]
                for n, x in zip(names, arr):
                    self.params.set(n, x)
        self._update_env(self.t)

    def say(self, severity: int, text: str) -> None:
        """Send a STATUSTEXT (and log it): severity 0 (EMERGENCY) .. 7 (DEBUG)."""
        self.statustexts.append((self.t_us, severity, text))
        self._send(self.mav.statustext_encode(severity, text.encode()[:50]))
        if self._log is not None:
            self._log.message(self.t_us, "WARNING" if severity <= 4 else "INFO", text)

    # -------------------------------------------------------------- physics
    def advance(self, n: int = 1) -> None:
        """Run ``n`` physics steps (each ``dt`` s), with control, streams and log."""
        if self._fast:
            self._advance_compiled(n)
        else:
            self._advance_reference(n)

    # sensor samples the estimator took last (what telemetry and the log report)
    @property
    def imu(self):
        """The newest IMU sample of the estimator's sensor suite (None before the first)."""
        return self.estimator.latest.get("imu")

    @property
    def mag(self):
        return self.estimator.latest.get("mag")

    @property
    def baro(self):
        return self.estimator.latest.get("baro")

    @property
    def gps(self):
        return self.estimator.latest.get("gps")

    def _after_step(self) -> None:
        t_us = self.k * self.dt_us
        if t_us >= self._next_due:
            self._streams(t_us)
        if self._log is not None and t_us >= self._next_log_us:
            self._log_sample(t_us)

    def _reset_nonfinite(self, state) -> np.ndarray:
        """The state at rest where ``state`` was (or at the origin when its position is not finite)."""
        return apply_ground(initial_state(tuple(state[0:3]) if np.all(np.isfinite(state[0:3]))
                                          else tuple(self.origin)))

    def _on_diverged(self, last, t: float) -> np.ndarray:
        """The stepping core's divergence policy (:func:`px4_smc.sim.step.diverged`) for a run with no end.

        The physics step ending at ``t`` (s) left a state that is not finite (or beyond
        :attr:`divergence_limit`, none by default). ``simulate`` ends the flight there; the fake vehicle cannot end, so it restarts the plant
        at rest where ``last`` (the state before the step) was, stops the motors, disarms and says so
        (STATUSTEXT CRITICAL), as PX4 disarms on a detected crash. Returns the state to go on from.
        """
        self.divergences += 1
        self.motors = np.zeros(4)
        self.say(2, f"Simulator: plant diverged at t={t:.3f} s, reset to rest")
        if self.armed:
            self._disarm("Disarmed: simulation diverged")
        return self._reset_nonfinite(last)

    def _advance_reference(self, n: int) -> None:
        """The readable path: one step of the stepping core's readable plant per physics step."""
        v, g, dt, ratio = self.vehicle, self.g, self.dt, self.ratio
        estimator = self.estimator
        for _ in range(n):
            k = self.k
            t = k * dt
            if k % ratio == 0:
                self._update_env(t)
                self._supervise()
                self._control(t)
            state = self.state
            new = reference_step(state, self.motors, dt, v, g, self.wind, self.force_dist, self.torque_dist)
            if is_diverged(new, self.divergence_limit):
                new = self._on_diverged(state, t + dt)
            if self._has_gust:
                self.gust = gust_step(self.gust, dt, self.wind_model, self._rng)
            self.state = new
            self.k = k + 1
            estimator.step(self.k * dt, state, new, self.motors, (self.wind, self.force_dist, self.torque_dist))
            self._after_step()

    def _steps_until(self, t_next: float) -> int:
        """The first step count k' > k at which ``k' dt + TIME_TOL >= t_next`` (a sensor is due)."""
        dt, k = self.dt, self.k
        if not math.isfinite(t_next):
            return 1 << 62
        kd = max(k + 1, int(math.ceil((t_next - TIME_TOL) / dt)))
        while kd * dt + TIME_TOL < t_next:
            kd += 1
        while kd - 1 > k and (kd - 1) * dt + TIME_TOL >= t_next:
            kd -= 1
        return kd

    def _advance_compiled(self, n: int) -> None:
        """The compiled path: the plant in chunks of held motors between events (same flight), each
        chunk one call of the stepping core (:func:`px4_smc.sim.step.advance_held`)."""
        dt, ratio, dt_us = self.dt, self.ratio, self.dt_us
        estimator = self.estimator
        work, prev = self._work, self._prev
        end = self.k + n
        while self.k < end:
            k = self.k
            at_control = k % ratio == 0
            if at_control:
                t = k * dt
                self._update_env(t)
                self._supervise()
                self._control(t)
            # what the last control step, a command or the control API set (held over the chunk)
            if self._vp_src is not self.vehicle:
                self._vp = np.array(pack_vehicle(self.vehicle, self.g))
                self._vp_src = self.vehicle
            env = self._env
            env[0:3] = self.wind
            env[3:6] = self.force_dist
            env[6:9] = self.torque_dist
            motors = self.motors = np.asarray(self.motors, dtype=float)
            # the chunk ends at the next event that reads or changes the state: control step,
            # sensor sample, log sample (streams read only what those set, see below)
            next_sample = estimator.next_sample_time if self._truth else estimator.suite.next_time
            k_end = min(end, (k // ratio + 1) * ratio, self._steps_until(next_sample))
            if self._log is not None:
                k_end = min(k_end, max(k + 1, -(-self._next_log_us // dt_us)))
            work[:] = self.state
            took, diverged = advance_held(work, prev, motors, dt, self._vp, self._env, k_end - k,
                                          self.divergence_limit)
            if diverged:  # the chunk ends at the diverged step (the reference path's step for step)
                k_end = k + took
                work[:] = self._on_diverged(prev, k_end * dt)
            m = k_end - k
            if self._has_gust:
                for _ in range(m):
                    self.gust = gust_step(self.gust, dt, self.wind_model, self._rng)
            self.state = work.copy()
            # streams due inside the chunk, at their own step times: their messages are built from
            # the estimate, the sensor samples and the modes, none of which changes inside a chunk
            while True:
                k_due = max(k + 1, -(-self._next_due // dt_us))  # the step after which it goes out
                if k_due >= k_end:
                    break
                self._streams(k_due * dt_us)
            self.k = k_end
            estimator.step(k_end * dt, prev, self.state, self.motors, (self.wind, self.force_dist, self.torque_dist))
            self._after_step()

    def _update_env(self, t: float) -> None:
        sc = self.scenario
        ts = None if self._scenario_t0_us is None else t - self._scenario_t0_us * 1e-6
        gust = self.gust if self._has_gust else None
        if sc is not None and ts is not None:
            if self._env_profiles_zero:
                # what WindModel.at and the profiles' at() return for profiles without terms (zeros
                # added: the same sums), without building them 250 times a second
                w = self._steady_wind + _ZERO3
                self.wind = (w if gust is None else w + gust) + self.extra_wind
                self.force_dist = _ZERO3 + self.extra_force
                self.torque_dist = _ZERO3 + self.extra_torque
            else:
                self.wind = self.wind_model.at(ts, gust) + self.extra_wind
                self.force_dist = np.asarray(sc.disturbances.force.at(ts), dtype=float) + self.extra_force
                self.torque_dist = np.asarray(sc.disturbances.torque.at(ts), dtype=float) + self.extra_torque
        else:
            self.wind = self.wind_model.at(0.0, gust) + self.extra_wind if sc is None else \
                self.wind_model.steady + (gust if gust is not None else 0.0) + self.extra_wind
            self.force_dist = self.extra_force.copy()
            self.torque_dist = self.extra_torque.copy()
        if self.airframe is not None and (self.airframe.linear_drag or self.airframe.linear_rot_drag):
            # the airframe's linear drag (SIH), held over the control period like the disturbances
            acc, ang = self.airframe.drag(self.state, self.wind)
            self.force_dist = self.force_dist + acc
            self.torque_dist = self.torque_dist + ang

    # ------------------------------------------------------------- control
    def _rebuild_position_law(self) -> None:
        P = self.params
        names = [f for f in Px4PositionParams.__dataclass_fields__ if f in P]
        self._pos_law = Px4PositionLaw(Px4PositionParams(gravity=self.g, **{n: P[n] for n in names}))
        att = self._att_base
        self._px4_att = Px4AttitudeLaw(replace(att, **{n: P[n] for n in att.__dataclass_fields__ if n in P}))
        if self.inner_name == "px4":
            self._inner = self._phys.compiled_inner(self._px4_att) if self._fast else self._px4_att

    def _reset_laws(self) -> None:
        self._pos_state = self._pos_law.initial_state()
        self._inner_state = self._inner.initial_state()
        self._rate_state = Px4AttitudeState()

    def offboard_live(self) -> bool:
        """True while the last setpoint is younger than COM_OF_LOSS_T."""
        if self.last_sp_us is None:
            return False
        return self.t_us - self.last_sp_us <= self.params["COM_OF_LOSS_T"] * 1e6

    @property
    def landed(self) -> bool:
        """On the ground (the land detector's verdict)."""
        return self.state[2] >= self.origin[2] - 0.02 and abs(self.state[5]) < 0.1

    def _supervise(self) -> None:
        t_us = self.t_us
        P = self.params
        if self.state[2] < self.origin[2] - 0.3:
            if not self.took_off and self.armed:
                self.took_off = True
            self.landed_since_us = None
        elif self.landed:
            if self.landed_since_us is None:
                self.landed_since_us = t_us
        if self.mode == "OFFBOARD" and self.armed and not self.offboard_live():
            action = _OBL_ACTION.get(int(P["COM_OBL_RC_ACT"]), "POSCTL")
            self.failsafe = True
            self._set_mode(action)
            self.say(4, f"Offboard signal lost: failsafe {_MODE_TEXT.get(action, action)}")
        if self.armed and self.landed_since_us is not None:
            if not self.took_off and t_us - self.arm_time_us >= P["COM_DISARM_PRFLT"] * 1e6 \
                    and P["COM_DISARM_PRFLT"] > 0:
                self._disarm("Disarmed by auto preflight disarming")
            elif self.took_off and t_us - self.landed_since_us >= P["COM_DISARM_LAND"] * 1e6 \
                    and P["COM_DISARM_LAND"] > 0:
                self._disarm("Disarmed by landing")
        if self.mode == "TAKEOFF" and self._hold_target is not None and self.armed:
            if abs(self.state[2] - self._hold_target[2]) < 0.2:
                self._set_mode("HOLD")
        if self.mode == "RTL" and self._hold_target is not None and self.armed:
            if math.hypot(self.state[0] - self.origin[0], self.state[1] - self.origin[1]) < 1.0:
                self._set_mode("LAND")
                # PX4's RTL lands at home, not where the return ended (up to 1 m away)
                self._hold_target = (float(self.origin[0]), float(self.origin[1]), float(self.state[2]),
                                     float(self.state[8]))
                self._hold_idle = False

    def _control(self, t: float) -> None:
        est = self.estimator.estimate(t)
        if self._ekf2_error is not None:
            est = self._ekf2_error.apply(est)
        self.est = est
        if not self.armed:
            self.tau = np.array([1.0, 0.0, 0.0, 0.0])
            self.motors = np.zeros(4)
            self.target = self.rate_sp = None
            return
        u_px4 = None
        dt = self.dt_ctrl
        target = None
        rate_sp = None
        if self.mode == "OFFBOARD" and self.setpoint is not None:
            kind, sp = self.setpoint
            if kind == "attitude":
                target = sp
            elif kind == "rates":
                rate_sp, thrust = sp
                target = None
            else:
                target, self._pos_state, _ = self._pos_law.step(self._pos_state, est, sp, dt)
        elif self.mode == "OFFBOARD":
            target = None
        else:
            target = self._auto_target(est, dt)
        if rate_sp is not None:
            u, self._rate_state = self._px4_att._rate_pid(self._rate_state, est, list(rate_sp), dt)
            s = self._px4_att.params.torque_scale
            tau = np.array([1.0 + thrust, -s * u[1], -s * u[0], s * u[2]])
            u_px4 = u
        elif target is None:
            tau = np.array([1.0, 0.0, 0.0, 0.0])
        else:
            (tp, tr, ty), self._inner_state, out = self._inner.step(self._inner_state, est, target, dt)
            tau = np.array([target.tau_thrust, tp, tr, ty])
            if "rate_sp_p" in out:
                rate_sp = (out["rate_sp_p"], out["rate_sp_q"], out["rate_sp_r"])
                u_px4 = (out["u_roll"], out["u_pitch"], out["u_yaw"])
        if self.landed and not self.took_off and tau[0] - 1.0 < self.hover * 0.5:
            # on the ground below half hover thrust: idle, integrators held (PX4's maybe_landed)
            self._inner_state = self._inner.initial_state()
            tau[1:] = 0.0
            u_px4 = None
        self.target, self.rate_sp = target, rate_sp
        self.tau = tau
        if self.airframe is not None:  # PX4's allocation for the airframe, then the rotors' lag
            u = u_px4 if u_px4 is not None else (0.0, 0.0, 0.0)
            cmd, sat = self.airframe.allocate(u[0], u[1], u[2], float(tau[0]) - 1.0)
            self._set_saturation(sat)
            a = self.airframe.motor_alpha(dt)
            m = np.asarray(self.motors, dtype=float)
            self.motors = m + a * (cmd - m)
        elif self._fast:  # the same mixer kernel, compiled
            motors = np.empty(4)
            self._phys.mix(tau, float(self.vehicle.pwm_min), float(self.vehicle.pwm_max), motors)
            self.motors = motors
        else:
            self.motors = motors_from_virtual(tau, self.vehicle)

    def _set_saturation(self, sat) -> None:
        """The allocator's saturation, for the rate controller's next step (PX4's control_allocator_status)."""
        for name in ("_inner_state", "_rate_state"):
            st = getattr(self, name)
            if isinstance(st, Px4AttitudeState):
                if st.saturation != sat:
                    setattr(self, name, replace(st, saturation=sat))
            elif isinstance(st, np.ndarray) and st.shape == (self._phys.PX4_CS_SIZE,):  # the compiled law's
                st[self._phys.PX4_CS_SAT:self._phys.PX4_CS_SAT + 3] = sat

    def _auto_target(self, est, dt):
        """HOLD, POSCTL, ALTCTL, TAKEOFF, LAND, RTL: PX4's position controller on a fixed target;
        MISSION: on the trajectory of :class:`sitl.navigator.MissionMode`."""
        if self.mode == "MISSION":
            traj = self.navigator.step(dt)
            if traj is None:
                return None
            target, self._pos_state, _ = self._pos_law.step(self._pos_state, est, traj, dt)
            return target
        if self._hold_target is None:
            self._set_hold_here()
        if self._hold_idle and self.mode not in ("TAKEOFF",):
            return None  # armed on the ground in a hold mode: motors idle, as PX4 (no takeoff)
        x, y, z, yaw = self._hold_target
        if self.mode == "LAND":
            traj = Px4Trajectory((x, y, math.nan), (math.nan, math.nan, self.params["MPC_LAND_SPEED"]),
                                 yaw=yaw)
        else:
            traj = Px4Trajectory((x, y, z), yaw=yaw)
        target, self._pos_state, _ = self._pos_law.step(self._pos_state, est, traj, dt)
        return target

    def _set_hold_here(self) -> None:
        s = self.state
        if self.mode == "TAKEOFF":
            z = self.origin[2] - self.params["MIS_TAKEOFF_ALT"]
            self._hold_target = (float(s[0]), float(s[1]), float(z), float(s[8]))
            self._hold_idle = False
        elif self.mode == "RTL":
            self._hold_target = (float(self.origin[0]), float(self.origin[1]), float(min(s[2], self.origin[2] - 5)),
                                 float(s[8]))
            self._hold_idle = self.landed
        else:
            self._hold_target = (float(s[0]), float(s[1]), float(s[2]), float(s[8]))
            self._hold_idle = self.landed

    def _set_mode(self, name: str) -> None:
        if name == self.mode:
            return
        if self.mode == "MISSION":
            self.navigator.deactivate()
        self.mode = name
        self._hold_target = None
        self._pos_state = self._pos_law.initial_state()
        if name != "OFFBOARD":
            self.setpoint = None if self.armed else self.setpoint
        else:
            self.failsafe = False
            if self.armed and self._scenario_t0_us is None:
                self._scenario_t0_us = self.t_us
        if name == "MISSION" and self.armed:
            self.navigator.activate()
        self._state_changed()

    def _arm(self) -> None:
        self.armed = True
        self.arm_time_us = self.t_us
        self.took_off = False
        self.failsafe = False
        self.landed_since_us = self.t_us if self.landed else None
        self._hold_target = None
        self._reset_laws()
        if self.mode == "OFFBOARD" and self._scenario_t0_us is None:
            self._scenario_t0_us = self.t_us
        self._open_log()
        if self.mode == "MISSION":
            self.navigator.activate()
        self._state_changed()

    def _disarm(self, why: str = "") -> None:
        self.armed = False
        self.motors = np.zeros(4)
        self.tau = np.array([1.0, 0.0, 0.0, 0.0])
        if why:
            self.say(6, why)
        self._state_changed()
        self._close_log()

    def _state_changed(self) -> None:
        # An extra HEARTBEAT right away, so that clients see a mode or arming change without
        # waiting up to 1 s for the next periodic one (PX4 only has the periodic one).
        self._send(self._build("HEARTBEAT", self.t_us))
        if self._log is not None:
            self._log.status(self.t_us, modes.NAV_STATE_OF.get(self.mode, 0), self.armed, self.arm_time_us,
                             self.failsafe)

    # ---------------------------------------------------------- messages in
    def handle(self, msg, link: str | None = None) -> None:
        """Act on one received message (``link`` = the name of the link it came on)."""
        mtype = msg.get_type()
        tgt = getattr(msg, "target_system", 0)
        if tgt not in (0, 1) and mtype not in ("TIMESYNC",):
            return
        if mtype.startswith("MISSION_"):
            if self.missions.handle(msg, link, self.t_us):
                return
        elif mtype.startswith("LOG_"):
            if self.log_server.handle(msg, link):
                return
        elif mtype == "FILE_TRANSFER_PROTOCOL":
            self.ftp.handle(msg, link, self.t_us)
            return
        fn = getattr(self, "_on_" + mtype, None)
        if fn is not None:
            fn(msg, link)

    def _send(self, msg, link: str | None = None) -> None:
        self.outbox.append((msg, link))

    def service(self) -> None:
        """Transfers in progress: mission retries and timeouts, LOG_DATA and FTP burst packets.

        The endpoint calls it every clock turn (also while a lockstep clock is held), so downloads
        go on at a bounded rate whatever the simulation does.
        """
        self.missions.tick(self.t_us)
        self.log_server.pump()
        self.ftp.pump(self.t_us)

    def _busy_log(self):
        return self._log._log.path if self._log is not None else None

    def _plan_changed(self, mission_type: int) -> None:
        if mission_type == 0:
            self.navigator.plan_changed()

    def _mission_set_current(self, seq: int) -> None:
        self.navigator.set_current(seq)

    def _on_COMMAND_LONG(self, msg, link) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._command(msg.command, params, msg, link)

    def _on_COMMAND_INT(self, msg, link) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
        self._command(msg.command, params, msg, link)

    def _command(self, cmd: int, params: tuple, msg, link) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent(), int(cmd))
        prev = self._last_cmd.get(src)
        key = tuple(float("nan") if p != p else p for p in params)
        if (prev is not None and prev[2] != _TEMP and _same(prev[0], key)
                and self.t_us - prev[1] <= DUPLICATE_WINDOW_US):
            result = prev[2]  # a resent copy: answer again, act once
        else:
            try:
                result = self._execute(int(cmd), params, link)
            except (ValueError, OverflowError):  # NaN / out-of-range where a number is needed
                result = _DENIED
            self.commands_acted += 1
            self._last_cmd[src] = (key, self.t_us, result)
        self._send(self.mav.command_ack_encode(int(cmd), result, 0, 0, src[0], src[1]), link)
        for m in getattr(self, "_after_ack", ()):
            self._send(m, link)
        self._after_ack = []

    def _execute(self, cmd: int, p: tuple, link) -> int:
        M = mavlink
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            force = p[1] == _FORCE_ARM
            if p[0] >= 0.5:
                if self.armed:
                    return _ACC
                if self.mode == "OFFBOARD" and not self.offboard_live() and not force:
                    self.say(4, "Arming denied: offboard signal lost")
                    return _TEMP
                self._arm()
                return _ACC
            if not self.armed:
                return _ACC
            if not self.landed and not force:
                self.say(4, "Disarming denied: not landed")
                return _DENIED
            self._disarm("Disarmed by external command")
            return _ACC
        if cmd == M.MAV_CMD_DO_SET_MODE:
            name = modes.mode_from_custom(p[1], p[2]) if int(p[0]) & 1 else None
            if name is None:
                return _DENIED
            if name == "OFFBOARD" and self.armed and not self.offboard_live():
                self.say(4, "Switching to Offboard is currently not possible")
                return _TEMP
            if name == "TAKEOFF" and not self.armed:
                return _DENIED
            if name == "MISSION" and self.mode != "MISSION" and not self.navigator.can_run():
                self.say(2, "Switching to Mission is currently not available")  # PX4's printRejectMode
                return _TEMP
            self.failsafe = False
            self._set_mode(name)
            return _ACC
        if cmd == M.MAV_CMD_MISSION_START:
            if not self.navigator.can_run():
                self.say(2, "Switching to Mission is currently not available")
                return _TEMP
            first = int(p[0]) if p[0] == p[0] else 0
            if 0 < first < len(self.missions.plans[0]):
                self.missions.set_current(first)
            self.failsafe = False
            self._set_mode("MISSION")
            return _ACC
        if cmd == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            return _ACC if self.missions.set_current(int(p[0])) else _DENIED
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            if not self.armed:
                return _DENIED
            if p[6] == p[6] and p[6] != 0:  # AMSL altitude given
                alt = max(0.5, p[6] - (self.home.alt - self.origin[2]))
                if not self.params.in_range("MIS_TAKEOFF_ALT", alt):  # inf or 3e38 m: no take-off to there
                    return _DENIED
                self.params.set("MIS_TAKEOFF_ALT", alt)
            self._set_mode("TAKEOFF")
            self._hold_target = None
            return _ACC
        if cmd == M.MAV_CMD_NAV_LAND:
            self._set_mode("LAND")
            return _ACC
        if cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._set_mode("RTL")
            return _ACC
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = _msg_name(int(p[0]))
            if name is None or name not in _BUILDERS:
                return _UNSUP
            ln = self.links.get(link) if link is not None else None
            targets = [ln] if ln is not None else list(self.links.values())
            if not p[1] < 2**31:  # MESSAGE_INTERVAL.interval_us is an int32 (NaN fails this too)
                return _DENIED
            for ln in targets:
                iv = p[1]
                if iv == 0:
                    interval = ln.defaults.get(name, -1)
                elif iv < 0:
                    interval = -1
                else:
                    interval = max(int(iv), 1000)  # at most 1 kHz, the physics rate
                ln.interval[name] = interval
                ln.next_due[name] = self.t_us
            self._recompute_next_due()
            self._update_sensor_sampling()
            return _ACC
        if cmd == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            name = _msg_name(int(p[0]))
            if name is None:
                return _UNSUP
            ln = self.links.get(link) or next(iter(self.links.values()))
            self._after_ack = [self.mav.message_interval_encode(int(p[0]), ln.interval.get(name, 0)
                                                                if ln.interval.get(name, -1) > 0 else -1)]
            return _ACC
        if cmd == M.MAV_CMD_REQUEST_MESSAGE:
            name = _msg_name(int(p[0]))
            if name == "AUTOPILOT_VERSION":
                self._after_ack = [self._autopilot_version()]
                return _ACC
            if name is not None and name in _BUILDERS:
                self._after_ack = [self._build(name, self.t_us)]
                return _ACC
            return _UNSUP
        if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._after_ack = [self._autopilot_version()]
            return _ACC
        return _UNSUP

    def _autopilot_version(self):
        M = mavlink
        caps = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | M.MAV_PROTOCOL_CAPABILITY_FTP)
        version = (1 << 24) | (15 << 16) | (0 << 8) | 255  # "PX4 v1.15.0" (official)
        return self.mav.autopilot_version_encode(caps, version, version, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                 0, 0, 1, [0] * 18)

    def _on_SET_ATTITUDE_TARGET(self, msg, link) -> None:
        m = msg.type_mask
        if not m & _ATT_IGN_THROTTLE:
            if m & _ATT_THRUST_BODY_SET:
                tb = getattr(msg, "thrust_body", (0.0, 0.0, 0.0))
                thrust = -float(tb[2])
            else:
                thrust = float(msg.thrust)
        else:
            thrust = self._last_thrust()
        if not math.isfinite(thrust):
            return
        thrust = min(1.0, max(0.0, thrust))
        if not m & _ATT_IGN_ATTITUDE:
            q0, q1, q2, q3 = (float(c) for c in msg.q)
            n = math.sqrt(sum((q0 * q0, q1 * q1, q2 * q2, q3 * q3)))
            if not (math.isfinite(n) and n > 0.5):
                return
            q = (q0 / n, q1 / n, q2 / n, q3 / n)
            yaw_rate = 0.0 if m & _ATT_IGN_YAW_RATE else float(msg.body_yaw_rate)
            if not math.isfinite(yaw_rate):  # a NaN yaw-rate feed-forward made the inner loop's torques NaN
                return
            yaw_rate = min(_RATE_MAX, max(-_RATE_MAX, yaw_rate))
            sp = QuatTarget(quat_to_euler(np.array(q)), 1.0 + thrust, euler_rate=(0.0, 0.0, yaw_rate), quaternion=q)
            self._new_setpoint(("attitude", sp), msg.time_boot_ms)
        elif not (m & (_ATT_IGN_ROLL_RATE | _ATT_IGN_PITCH_RATE | _ATT_IGN_YAW_RATE)):
            rates = (float(msg.body_roll_rate), float(msg.body_pitch_rate), float(msg.body_yaw_rate))
            if all(math.isfinite(r) for r in rates):
                rates = tuple(min(_RATE_MAX, max(-_RATE_MAX, r)) for r in rates)
                self._new_setpoint(("rates", (rates, thrust)), msg.time_boot_ms)

    def _last_thrust(self) -> float:
        if self.setpoint is not None and self.setpoint[0] == "attitude":
            return self.setpoint[1].tau_thrust - 1.0
        return self.hover

    def _on_SET_POSITION_TARGET_LOCAL_NED(self, msg, link) -> None:
        if msg.coordinate_frame not in (mavlink.MAV_FRAME_LOCAL_NED,):
            return
        m = msg.type_mask
        pos = tuple(math.nan if m & b else float(v) for b, v in zip(_POS_IGN, (msg.x, msg.y, msg.z)))
        vel = tuple(math.nan if m & b else float(v) for b, v in zip(_VEL_IGN, (msg.vx, msg.vy, msg.vz)))
        acc = tuple(math.nan if m & b else float(v) for b, v in zip(_ACC_IGN, (msg.afx, msg.afy, msg.afz)))
        if all(math.isnan(c) for c in pos + vel + acc):
            return
        yaw = math.nan if m & _YAW_IGN else float(msg.yaw)
        yawspeed = math.nan if m & _YAWRATE_IGN else float(msg.yaw_rate)
        # NaN means "not set" (PX4's convention); inf or an absurd magnitude is refused, the previous
        # setpoint stays (an inf position or a 3e38 m/s feed-forward made the position loop NaN)
        lims = (_POS_MAX,) * 3 + (_VEL_ACC_MAX,) * 6 + (_POS_MAX, _RATE_MAX)
        if not all(c != c or abs(c) <= lim for c, lim in zip((*pos, *vel, *acc, yaw, yawspeed), lims)):
            return
        self._new_setpoint(("position", Px4Trajectory(pos, vel, acc, yaw, yawspeed)), msg.time_boot_ms)

    def _new_setpoint(self, sp, time_boot_ms: int) -> None:
        if self.setpoint is None or self.setpoint[0] != sp[0]:
            self._pos_state = self._pos_law.initial_state()
        self.setpoint = sp
        self.last_sp_us = self.t_us
        self.last_sp_time_boot_ms = int(time_boot_ms)
        self.setpoints_received += 1

    def _on_TIMESYNC(self, msg, link) -> None:
        if msg.tc1 == 0:
            self._send(self.mav.timesync_encode(self.t_us * 1000, msg.ts1), link)

    def _on_PARAM_REQUEST_LIST(self, msg, link) -> None:
        for i in range(len(self.params)):
            self._send(self._param_value(self.params.names[i]), link)

    def _on_PARAM_REQUEST_READ(self, msg, link) -> None:
        name = msg.param_id if msg.param_index < 0 else (
            self.params.names[msg.param_index] if msg.param_index < len(self.params) else None)
        if name in self.params:
            self._send(self._param_value(name), link)

    def _on_PARAM_SET(self, msg, link) -> None:
        name = msg.param_id
        if name not in self.params:
            return
        ptype = self.params.specs[name].type
        raw = decode_value(msg.param_value, ptype if msg.param_type == ptype else REAL32)
        if not self.params.in_range(name, raw):
            self.params_rejected += 1
            self._send(self._param_value(name), link)  # the value it keeps: the write did not take
            return
        self.set_param(name, raw)
        self._send(self._param_value(name), None)

    def _on_NAMED_VALUE_FLOAT(self, msg, link) -> None:
        name = "SIM_" + msg.name
        if name.startswith(("SIM_DIST_", "SIM_WIND_")) and name in self.params:
            if not self.params.in_range(name, msg.value):
                self.params_rejected += 1
                return
            self.set_param(name, msg.value)

    def set_param(self, name: str, value: float) -> None:
        """Set a parameter and apply it (plant, laws, disturbances)."""
        self.params.set(name, value)
        P = self.params
        if name.startswith(("SIM_DIST_", "SIM_WIND_")):
            self.extra_force[:] = (P["SIM_DIST_FX"], P["SIM_DIST_FY"], P["SIM_DIST_FZ"])
            self.extra_torque[:] = (P["SIM_DIST_TX"], P["SIM_DIST_TY"], P["SIM_DIST_TZ"])
            self.extra_wind[:] = (P["SIM_WIND_N"], P["SIM_WIND_E"], P["SIM_WIND_D"])
            self._update_env(self.t)
        elif name in ("SIM_MASS", "SIM_JX", "SIM_JY", "SIM_JZ", "SIM_K1", "SIM_T_MAX"):
            self.vehicle = replace(self.vehicle, mass=P["SIM_MASS"], Jx=P["SIM_JX"], Jy=P["SIM_JY"],
                                   Jz=P["SIM_JZ"], K1=P["SIM_K1"], T_max=P["SIM_T_MAX"])
        elif name in ("SIM_ACC_N", "SIM_GYO_N", "SIM_MAG_N", "SIM_PRS_N"):
            s = replace(self.cfg.sensors, accel_noise=P["SIM_ACC_N"], gyro_noise=P["SIM_GYO_N"],
                        mag_noise=P["SIM_MAG_N"], baro_noise=P["SIM_PRS_N"])
            self.cfg = replace(self.cfg, sensors=s)
            # the one sensor suite (the estimator's) takes the new noise from now on
            self.estimator.suite = SensorSuite.from_config(self.cfg, seed=self.seed)
        elif name.startswith(("MPC_", "MC_")):
            self._rebuild_position_law()

    def _param_value(self, name: str):
        spec = self.params.specs[name]
        return self.mav.param_value_encode(name.encode(), encode_value(self.params[name], spec.type), spec.type,
                                           len(self.params), self.params.index(name))

    # --------------------------------------------------------- messages out
    def _streams(self, t_us: int) -> None:
        cache: dict[str, Any] = {}
        for lname, ln, names in self._enabled:
            next_due, interval = ln.next_due, ln.interval
            for name in names:
                due = next_due[name]
                if t_us < due:
                    continue
                iv = interval[name]
                msg = cache.get(name)
                if msg is None:
                    msg = cache[name] = self._build(name, t_us)
                if isinstance(msg, list):
                    for m in msg:
                        self._send(m, lname)
                else:
                    self._send(msg, lname)
                due += iv
                next_due[name] = due if due > t_us else t_us + iv
        self._refresh_next_due()

    def _build(self, name: str, t_us: int):
        return _BUILDERS[name](self, t_us)

    def heartbeat(self):
        """The HEARTBEAT PX4 would send now."""
        M = mavlink
        status = M.MAV_STATE_ACTIVE if self.armed else M.MAV_STATE_STANDBY
        if self.failsafe and self.armed:
            status = M.MAV_STATE_CRITICAL
        return self.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4,
                                         modes.base_mode(self.mode, self.armed), modes.custom_mode(self.mode),
                                         status, 3)

    def geodetic(self, ned) -> tuple[float, float, float]:
        """NED position (m, relative to the sim origin) -> lat, lon (deg), alt AMSL (m)."""
        h = self.home
        return ned_to_geodetic(ned[0], ned[1], ned[2], h.lat, h.lon, h.alt)

    # ----------------------------------------------------------------- log
    def _open_log(self) -> None:
        if self.log_dir is None:
            return
        self._close_log()
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.flights += 1
        path = self.log_dir / f"flight_{self.flights:03d}.ulg"
        params = {n: (self.params[n], self.params.specs[n].type == INT32) for n in self.params.names}
        info = {"sys_name": "px4-smc fake vehicle", "ver_sw": "px4-smc sitl", "sys_mcu": "python",
                "inner_loop": self.inner_name, "sim_seed": str(self.seed)}
        try:
            self._log = _GuardedLog(FlightLogCls(path, self.t_us, params, info), self._log_failed)
        except OSError as exc:  # no room even for the header: fly without a log
            self._log_failed(exc)
            return
        self.log_paths.append(path)
        self._next_log_us = self.t_us

    def _close_log(self) -> None:
        log, self._log = self._log, None
        if log is not None:
            log.status(self.t_us, modes.NAV_STATE_OF.get(self.mode, 0), self.armed, self.arm_time_us,
                       self.failsafe)
            log.close()

    def _log_failed(self, exc: OSError) -> None:
        """A log write failed (full disk, quota): logging stops, the vehicle flies on, as PX4's logger."""
        self._log = None
        self.log_errors += 1
        self.say(2, f"Logging stopped: {getattr(exc, 'strerror', None) or exc}")

    def _log_sample(self, t_us: int) -> None:
        log = self._log
        pwm = pwm_from_virtual(self.tau) if self.armed else np.full(4, self.vehicle.pwm_min)
        log.sample(t_us, self.est, self.state, self.target, self.rate_sp, self.tau, self.motors, pwm,
                   self.imu, (self.force_dist, self.torque_dist, self.wind))
        if (t_us // 1_000_000) != ((t_us - self.log_interval_us) // 1_000_000):
            log.status(t_us, modes.NAV_STATE_OF.get(self.mode, 0), self.armed, self.arm_time_us, self.failsafe)
        self._next_log_us = t_us + self.log_interval_us

    def close(self) -> None:
        """Finish the current log (if any)."""
        self._close_log()


class _GuardedLog:
    """A FlightLog whose first write error (``ULogWriteError``: full disk, quota) is reported once and
    turns every later call into a no-op; the file stays readable up to its last whole flush."""

    __slots__ = ("_log", "_on_error", "_dead")

    def __init__(self, log, on_error) -> None:
        self._log, self._on_error, self._dead = log, on_error, False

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


_MODE_TEXT = {"POSCTL": "Position", "ALTCTL": "Altitude", "RTL": "Return", "LAND": "Land", "HOLD": "Hold"}


def _same(a: tuple, b: tuple) -> bool:
    return all((x == y) or (x != x and y != y) for x, y in zip(a, b))


def _msg_name(msg_id: int) -> str | None:
    cls = mavlink.mavlink_map.get(msg_id)
    return None if cls is None else cls.msgname


def _paper_smc_gains():
    path = gain_path("smc", "paper")
    return build(SmcGains, read_yaml(path)["gains"], str(path), "gains")


from .flightlog import FlightLog as FlightLogCls  # noqa: E402
from .ftp import FtpServer  # noqa: E402
from .logserver import LogServer  # noqa: E402
from .mission import MissionProtocol  # noqa: E402
from .navigator import MissionMode  # noqa: E402
from .telemetry import BUILDERS as _BUILDERS  # noqa: E402

"""The fake vehicle without sockets: a MAVLink adapter over the stepping core (:mod:`px4_smc.sim`).

:class:`VehicleCore` owns the plant, the environment, the sensors and estimator and PX4's control
loops, and composes the services of their own modules: :mod:`sitl.commander` (modes and arming),
:mod:`sitl.commands` (COMMAND_LONG / COMMAND_INT), :mod:`sitl.setpoints` (offboard setpoints'
type_mask decoding), :mod:`sitl.param_service` (the parameter list and PARAM_* protocol),
:mod:`sitl.streams` (stream rates and schedule), :mod:`sitl.flightlog` (one ULog per flight),
:mod:`sitl.telemetry` (the messages), :mod:`sitl.mission` / :mod:`sitl.navigator`,
:mod:`sitl.logserver` and :mod:`sitl.ftp`.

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
from dataclasses import replace
from operator import attrgetter
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.config import build, load_config, read_yaml
from px4_smc.control.base import AttitudeTarget
from px4_smc.control.px4_attitude import Px4AttitudeLaw, Px4AttitudeState, airframe_attitude_params
from px4_smc.control.px4_position import Px4PositionLaw, Px4PositionParams, Px4Trajectory
from px4_smc.control.smc import SmcAttitudeLaw, SmcGains
from px4_smc.gains import gain_path
from px4_smc.model.dynamics import initial_state, pack_vehicle
from px4_smc.model.ground import apply_ground
from px4_smc.model.mixer import hover_tau_thrust, motors_from_virtual, pwm_from_virtual
from px4_smc.model.px4_airframe import CommandDelay, Px4Airframe, load_airframe
from px4_smc.model.sensors import TIME_TOL, SensorSuite, ned_to_geodetic
from px4_smc.model.wind import WindModel, gust_step
from px4_smc.sim.env import SteadySpans
from px4_smc.sim.step import advance_held, is_diverged, reference_step
from px4_smc.sim.timing import Timing

from . import modes
from .commander import Commander
from .commands import DUPLICATE_WINDOW_US, MAV_RESULT, CommandService
from .estimation import Ekf2Error, Ekf2ErrorEmulation, Ekf2PositionError, TruthEstimator, make_estimator
from .flightlog import FlightRecorder
from .ftp import FtpServer
from .logserver import LogServer
from .mission import MissionProtocol
from .navigator import MissionMode
from .param_service import ParamProtocol, param_specs
from .params import INT32, ParamTable
from .setpoints import QuatTarget, decode_attitude_target, decode_position_target
from .streams import SENSOR_STREAMS, STREAM_RATES_GCS, STREAM_RATES_ONBOARD, StreamScheduler, interval_us
from .telemetry import BUILDERS as _BUILDERS

__all__ = ["VehicleCore", "QuatTarget", "STREAM_RATES_ONBOARD", "STREAM_RATES_GCS", "MAV_RESULT",
           "DUPLICATE_WINDOW_US"]

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


def _owned(path: str, doc: str) -> property:
    """A read-only attribute of the vehicle that one of its services owns (``"commander.mode"``)."""
    return property(attrgetter(path), doc=doc)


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
    ekf_position_error : Ekf2ErrorEmulation or PositionErrorModel, optional
        PX4 EKF2's error to put into the estimate the vehicle reports and its PX4-like position
        controller flies on: an :class:`sitl.estimation.Ekf2ErrorEmulation` (driven by the true
        motion, position and velocity: :class:`sitl.estimation.Ekf2Error`; ``configs/px4_ekf2/``), or a
        node's PositionErrorModel taken the other way (:class:`sitl.estimation.Ekf2PositionError`).
        Default: none.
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
        #: The airframe's command delay between the allocator and the rotors (Px4Airframe.command_delay)
        self._cmd_delay = CommandDelay(self.airframe.command_delay_steps(self.dt_ctrl) if self.airframe else 0)
        self.tau = np.array([1.0, 0.0, 0.0, 0.0])
        self.hover = hover_tau_thrust(self.vehicle, self.g) - 1.0
        self.params = ParamTable(param_specs(cfg, self.hover, self._att_base, airframe))
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.outbox: list[tuple[Any, str | None]] = []
        self.scheduler = StreamScheduler(self._build, self._send)
        for name, rates in (links or {"onboard": STREAM_RATES_ONBOARD}).items():
            self.add_link(name, rates)

        # modes and arming (PX4's commander)
        self.commander = Commander(self)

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
        #: The airframe's linear drag (force m/s^2 NED, torque rad/s^2 body), taken at each control step
        #: and held over the control period (as ``simulate --airframe`` holds it); None before the first.
        self._drag: tuple[np.ndarray, np.ndarray] | None = None
        self._has_drag = airframe is not None and bool(airframe.linear_drag or airframe.linear_rot_drag)
        self._profiles_run = scenario is not None and not self._env_profiles_zero
        self._env_spans = SteadySpans((self.wind_model.profile, scenario.disturbances.force,
                                       scenario.disturbances.torque)) if scenario is not None else None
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
        if ekf_position_error is None or not ekf_position_error.active:
            self._ekf2_error = None
        elif isinstance(ekf_position_error, Ekf2ErrorEmulation):
            self._ekf2_error = Ekf2Error(ekf_position_error)
        else:
            self._ekf2_error = Ekf2PositionError(ekf_position_error)
        self._work = np.zeros(12)
        self._prev = np.zeros(12)
        self._vp_src = None
        self._vp = np.zeros(12)
        self._env = np.zeros((1, 9))  # the chunk's environment when it is one row (advance_held's table)
        self._env_row = self._env[0]
        self.est = self.estimator.estimate(0.0)

        # the command and parameter services, and what comes in
        self.commands = CommandService(self)
        self.param_service = ParamProtocol(self.params, self.mav, self._send, self.set_param)
        self._handlers = {
            "COMMAND_LONG": self.commands.on_command_long, "COMMAND_INT": self.commands.on_command_int,
            "SET_ATTITUDE_TARGET": self._on_SET_ATTITUDE_TARGET,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_SET_POSITION_TARGET_LOCAL_NED,
            "TIMESYNC": self._on_TIMESYNC,
            "PARAM_REQUEST_LIST": self.param_service.on_request_list,
            "PARAM_REQUEST_READ": self.param_service.on_request_read,
            "PARAM_SET": self.param_service.on_set, "NAMED_VALUE_FLOAT": self.param_service.on_named_value_float,
        }
        self.statustexts: list[tuple[int, int, str]] = []
        self.divergences = 0  # physics steps that diverged (the plant restarted at rest, see _on_diverged)
        #: The stepping core's divergence limit (m from the origin): none, a fake vehicle may fly far (a
        #: mission, a replay 1 km up); a state that is not finite has diverged all the same.
        self.divergence_limit = math.inf

        # log
        self.recorder = FlightRecorder(log_dir, interval_us(log_rate), self.commander.status, self._log_failed)

        # the MAVLink micro-services PX4 serves besides commands and parameters (modules of their own)
        self.missions = MissionProtocol(self.mav, self._send, self.say, self._plan_changed,
                                        self._mission_set_current)
        self.navigator = MissionMode(self, self.missions)
        self.log_server = LogServer(self.mav, self._send, self.log_dir, busy=self._busy_log)
        self.ftp = FtpServer(self.mav, self._send, self.log_dir)
        self._update_sensor_sampling()

    # ---------------------------------------------- state of the services (their modules own it)
    mode = _owned("commander.mode", doc="The flight mode (PX4's name, e.g. ``HOLD``).")
    armed = _owned("commander.armed", doc="Armed.")
    failsafe = _owned("commander.failsafe", doc="In a failsafe (the offboard stream lost).")
    took_off = _owned("commander.took_off", doc="Left the ground since arming.")
    landed_since_us = _owned("commander.landed_since_us", doc="On the ground since (us), None in the air.")
    arm_time_us = _owned("commander.arm_time_us", doc="When the vehicle last armed (us).")
    commands_acted = _owned("commands.acted", doc="Commands acted on (resent copies not).")
    params_rejected = _owned("param_service.rejected", doc="PARAM_SET / NAMED_VALUE_FLOAT outside a parameter's range.")
    links = _owned("scheduler.links", doc="Link name -> its stream schedule.")
    log_dir = _owned("recorder.log_dir", doc="Where the flights' ULogs go (None: no log).")
    log_interval_us = _owned("recorder.interval_us", doc="The log's sample interval (us).")
    log_paths = _owned("recorder.paths", doc="The ULogs written, in order.")
    flights = _owned("recorder.flights", doc="Flights logged.")
    log_errors = _owned("recorder.errors", doc="Log writes that failed (logging then stops; the vehicle flies on).")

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
        self.scheduler.add_link(name, rates, self.k * self.dt_us)
        self._update_sensor_sampling()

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
        estimator.sample_sensors = self.log_dir is not None or self.scheduler.reads_any(SENSOR_STREAMS)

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
        self._update_env(self.t, control=True)

    def say(self, severity: int, text: str) -> None:
        """Send a STATUSTEXT (and log it): severity 0 (EMERGENCY) .. 7 (DEBUG)."""
        self.statustexts.append((self.t_us, severity, text))
        self._send(self.mav.statustext_encode(severity, text.encode()[:50]))
        self.recorder.message(self.t_us, "WARNING" if severity <= 4 else "INFO", text)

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
        if t_us >= self.scheduler.next_due:
            self._streams(t_us)
        rec = self.recorder
        if rec.log is not None and t_us >= rec.next_us:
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
        self._cmd_delay.reset()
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
                self._update_env(t, control=True)
                self._supervise()
                self._control(t)
            elif self._has_gust or self._profiles_live():
                self._update_env(t)  # at every physics step (px4_smc.sim.env.ENV_EVALUATED)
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
                self._update_env(t, control=True)
                self._supervise()
                self._control(t)
            # what the last control step, a command or the control API set (held over the chunk)
            if self._vp_src is not self.vehicle:
                self._vp = np.array(pack_vehicle(self.vehicle, self.g))
                self._vp_src = self.vehicle
            motors = self.motors = np.asarray(self.motors, dtype=float)
            # the chunk ends at the next event that reads or changes the state: control step,
            # sensor sample, log sample (streams read only what those set, see below)
            next_sample = estimator.next_sample_time if self._truth else estimator.suite.next_time
            k_end = min(end, (k // ratio + 1) * ratio, self._steps_until(next_sample))
            if self.recorder.log is not None:
                k_end = min(k_end, max(k + 1, -(-self.recorder.next_us // dt_us)))
            work[:] = self.state
            # the environment of every step of the chunk: one row while it does not change over the
            # chunk, else a row a step (and the gust after each), as the reference path evaluates it
            rows = None
            live = self._profiles_run and self._scenario_t0_us is not None  # _profiles_live, inlined
            if self._has_gust or live:
                still = not live or self._env_steady(k, k_end - 1)
                if self._has_gust or not still:
                    gust0, rng0 = self.gust, self._rng.bit_generator.state
                    rows = self._env_rows(k, k_end - k, at_control, still)
                elif not at_control:
                    self._update_env(k * dt)
            env = self._env_row
            env[0:3] = self.wind
            env[3:6] = self.force_dist
            env[6:9] = self.torque_dist
            took, diverged = advance_held(work, prev, motors, dt, self._vp, self._env if rows is None else rows,
                                          k_end - k, self.divergence_limit)
            if diverged:  # the chunk ends at the diverged step (the reference path's step for step)
                if rows is not None and k + took < k_end:  # the environment and gust of the steps taken only
                    self.gust, self._rng.bit_generator.state = gust0, rng0
                    rows = self._env_rows(k, took, at_control, still)
                k_end = k + took
                work[:] = self._on_diverged(prev, k_end * dt)
            self.state = work.copy()
            # streams due inside the chunk, at their own step times: their messages are built from
            # the estimate, the sensor samples and the modes, none of which changes inside a chunk,
            # and the environment, that of the step before them
            while True:
                k_due = max(k + 1, -(-self.scheduler.next_due // dt_us))  # the step after which it goes out
                if k_due >= k_end:
                    break
                if rows is not None:
                    self._set_env_row(rows[k_due - 1 - k])
                self._streams(k_due * dt_us)
            if rows is not None:
                self._set_env_row(rows[k_end - 1 - k])
            self.k = k_end
            estimator.step(k_end * dt, prev, self.state, self.motors, (self.wind, self.force_dist, self.torque_dist))
            self._after_step()

    def _profiles_live(self) -> bool:
        """True while the scenario's wind and disturbance profiles run (their clock started, terms there)."""
        return self._profiles_run and self._scenario_t0_us is not None

    def _env_steady(self, k_a: int, k_b: int) -> bool:
        """True when the scenario's profiles take one value at every physics step ``k_a`` .. ``k_b``
        (:class:`px4_smc.sim.env.SteadySpans`, at the times :meth:`_env_base` uses)."""
        t0, dt = self._scenario_t0_us * 1e-6, self.dt
        return self._env_spans.covers(k_a * dt - t0, k_b * dt - t0)

    def _env_rows(self, k: int, m: int, at_control: bool, still: bool) -> np.ndarray:
        """The environment of physics steps ``k`` .. ``k + m - 1``, a row each (wind, force, torque), as the
        reference path evaluates it step by step (:meth:`_update_env`, the gust stepped after each step);
        ``still``: the profiles hold one value over the steps (:meth:`_env_steady`), so only the gust
        moves and the rows are one sum. ``wind``, ``force_dist``, ``torque_dist`` are left at the last
        step's, ``gust`` after it. At a control step the first row is the one just set."""
        rows = np.empty((m, 9))
        dt = self.dt
        if still:  # at a control step, the base _update_env has just evaluated at step k
            w, force, torque = self._base if at_control else self._env_base(k * dt)
            gusts = np.empty((m, 3))
            for i in range(m):
                gusts[i] = self.gust
                self.gust = gust_step(self.gust, dt, self.wind_model, self._rng)
            rows[:, 0:3] = (w + gusts) + self.extra_wind  # (w + gust) + extra, as _update_env adds them
            rows[:, 3:6], rows[:, 6:9] = self._add_drag(force, torque, False)
            self._set_env_row(rows[m - 1])
            return rows
        for i in range(m):
            if i > 0 or not at_control:
                self._update_env((k + i) * dt)
            rows[i, 0:3] = self.wind
            rows[i, 3:6] = self.force_dist
            rows[i, 6:9] = self.torque_dist
            if self._has_gust:
                self.gust = gust_step(self.gust, dt, self.wind_model, self._rng)
        return rows

    def _set_env_row(self, row: np.ndarray) -> None:
        self.wind, self.force_dist, self.torque_dist = row[0:3], row[3:6], row[6:9]

    def _update_env(self, t: float, control: bool = False) -> None:
        """The environment at time ``t`` (s): the scenario's wind and disturbance profiles (their clock
        starts when the vehicle first enters OFFBOARD armed), the gust, the injected ``SIM_*`` terms, and
        the airframe's linear drag, taken anew when ``control`` (a control step, a command) and held
        between."""
        self._base = w, force, torque = self._env_base(t)
        self.wind = (w + self.gust if self._has_gust else w) + self.extra_wind
        self.force_dist, self.torque_dist = self._add_drag(force, torque, control)

    def _env_base(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The wind at ``t`` (s) without the gust and the injected wind, and the force and torque
        disturbances with the injected ones (the airframe's drag not yet added)."""
        sc = self.scenario
        if sc is not None and self._scenario_t0_us is not None:
            if self._env_profiles_zero:
                # what WindModel.at and the profiles' at() return for profiles without terms (zeros
                # added: the same sums), without building them at every physics step
                return self._steady_wind + _ZERO3, _ZERO3 + self.extra_force, _ZERO3 + self.extra_torque
            ts = t - self._scenario_t0_us * 1e-6
            return (self.wind_model.at(ts), np.asarray(sc.disturbances.force.at(ts), dtype=float) + self.extra_force,
                    np.asarray(sc.disturbances.torque.at(ts), dtype=float) + self.extra_torque)
        if sc is None:
            w = self.wind_model.at(0.0)
        else:  # the scenario's clock not started: its steady wind (+ 0.0 where no gust is added, as before)
            w = self.wind_model.steady if self._has_gust else self.wind_model.steady + 0.0
        return w, self.extra_force.copy(), self.extra_torque.copy()

    def _add_drag(self, force: np.ndarray, torque: np.ndarray, control: bool) -> tuple[np.ndarray, np.ndarray]:
        """``force``, ``torque`` with the airframe's linear drag (SIH) added: taken from the state and
        the wind when ``control``, else the one taken last, held over the control period (as
        ``simulate --airframe`` holds it)."""
        if not self._has_drag:
            return force, torque
        if control or self._drag is None:
            self._drag = self.airframe.drag(self.state, self.wind)
        acc, ang = self._drag
        return force + acc, torque + ang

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
        return self.commander.offboard_live()

    @property
    def landed(self) -> bool:
        """On the ground (the land detector's verdict)."""
        return self.state[2] >= self.origin[2] - 0.02 and abs(self.state[5]) < 0.1

    def _supervise(self) -> None:
        self.commander.supervise()

    def _control(self, t: float) -> None:
        est = self.estimator.estimate(t)
        if self._ekf2_error is not None:
            est = self._ekf2_error.apply(est)
        self.est = est
        if not self.armed:
            self.tau = np.array([1.0, 0.0, 0.0, 0.0])
            self.motors = np.zeros(4)
            self._cmd_delay.reset()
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
        if self.airframe is not None:  # PX4's allocation for the airframe, its command delay, the rotors' lag
            u = u_px4 if u_px4 is not None else (0.0, 0.0, 0.0)
            cmd, sat = self.airframe.allocate(u[0], u[1], u[2], float(tau[0]) - 1.0)
            self._set_saturation(sat)
            a = self.airframe.motor_alpha(dt)
            m = np.asarray(self.motors, dtype=float)
            self.motors = m + a * (self._cmd_delay(cmd) - m)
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
        cm = self.commander
        if cm.hold_target is None:
            cm.set_hold_here()
        if cm.hold_idle and cm.mode not in ("TAKEOFF",):
            return None  # armed on the ground in a hold mode: motors idle, as PX4 (no takeoff)
        x, y, z, yaw = cm.hold_target
        if self.mode == "LAND":
            traj = Px4Trajectory((x, y, math.nan), (math.nan, math.nan, self.params["MPC_LAND_SPEED"]),
                                 yaw=yaw)
        else:
            traj = Px4Trajectory((x, y, z), yaw=yaw)
        target, self._pos_state, _ = self._pos_law.step(self._pos_state, est, traj, dt)
        return target

    # the commander's transitions, called by the services and the navigator
    def _set_mode(self, name: str) -> None:
        self.commander.set_mode(name)

    def _arm(self) -> None:
        self.commander.arm()

    def _disarm(self, why: str = "") -> None:
        self.commander.disarm(why)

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
        fn = self._handlers.get(mtype)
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
        return self.recorder.log.path if self.recorder.log is not None else None

    def _plan_changed(self, mission_type: int) -> None:
        if mission_type == 0:
            self.navigator.plan_changed()

    def _mission_set_current(self, seq: int) -> None:
        self.navigator.set_current(seq)

    def _on_SET_ATTITUDE_TARGET(self, msg, link) -> None:
        sp = decode_attitude_target(msg, self._last_thrust())
        if sp is not None:
            self._new_setpoint(sp, msg.time_boot_ms)

    def _last_thrust(self) -> float:
        if self.setpoint is not None and self.setpoint[0] == "attitude":
            return self.setpoint[1].tau_thrust - 1.0
        return self.hover

    def _on_SET_POSITION_TARGET_LOCAL_NED(self, msg, link) -> None:
        sp = decode_position_target(msg)
        if sp is not None:
            self._new_setpoint(sp, msg.time_boot_ms)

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

    def set_param(self, name: str, value: float) -> None:
        """Set a parameter and apply it (plant, laws, disturbances)."""
        self.params.set(name, value)
        P = self.params
        if name.startswith(("SIM_DIST_", "SIM_WIND_")):
            self.extra_force[:] = (P["SIM_DIST_FX"], P["SIM_DIST_FY"], P["SIM_DIST_FZ"])
            self.extra_torque[:] = (P["SIM_DIST_TX"], P["SIM_DIST_TY"], P["SIM_DIST_TZ"])
            self.extra_wind[:] = (P["SIM_WIND_N"], P["SIM_WIND_E"], P["SIM_WIND_D"])
            self._update_env(self.t, control=True)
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

    # --------------------------------------------------------- messages out
    def _streams(self, t_us: int) -> None:
        self.scheduler.emit(t_us)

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
        params = {n: (self.params[n], self.params.specs[n].type == INT32) for n in self.params.names}
        info = {"sys_name": "px4-smc fake vehicle", "ver_sw": "px4-smc sitl", "sys_mcu": "python",
                "inner_loop": self.inner_name, "sim_seed": str(self.seed)}
        self.recorder.open(self.t_us, params, info)

    def _close_log(self) -> None:
        self.recorder.close(self.t_us)

    def _log_failed(self, exc: OSError) -> None:
        """A log write failed (full disk, quota): logging has stopped, the vehicle flies on and says so."""
        self.say(2, f"Logging stopped: {getattr(exc, 'strerror', None) or exc}")

    def _log_sample(self, t_us: int) -> None:
        pwm = pwm_from_virtual(self.tau) if self.armed else np.full(4, self.vehicle.pwm_min)
        self.recorder.sample(t_us, self.est, self.state, self.target, self.rate_sp, self.tau, self.motors, pwm,
                             self.imu, (self.force_dist, self.torque_dist, self.wind))

    def close(self) -> None:
        """Finish the current log (if any)."""
        self._close_log()


def _paper_smc_gains():
    path = gain_path("smc", "paper")
    return build(SmcGains, read_yaml(path)["gains"], str(path), "gains")

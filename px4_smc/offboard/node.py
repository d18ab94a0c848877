"""The asyncio offboard node: MAVLink telemetry in, SMC (or PID) attitude + thrust setpoints out.

Start-up, as PX4 wants it
-------------------------
1. open the link (``accept_from`` the autopilot when its ids are configured)
   and send our own HEARTBEAT at 1 Hz (an onboard controller);
2. wait for the autopilot's HEARTBEAT; from then on accept only its ids;
3. MAV_CMD_SET_MESSAGE_INTERVAL for ATTITUDE_QUATERNION, LOCAL_POSITION_NED
   (or ODOMETRY), HIGHRES_IMU and EXTENDED_SYS_STATE;
4. PARAM_REQUEST_READ of the hover thrust (MPC_THR_HOVER) and COM_OF_LOSS_T;
5. stream setpoints (level, current yaw, zero thrust) for ``preflight_s`` of
   vehicle time — PX4 enables offboard only after a proof-of-life stream of > 1 s
   at > 2 Hz — then DO_SET_MODE OFFBOARD and arm;
6. fly the scenario (its first segment is the take-off) on the vehicle's clock;
7. AUTO.LAND, wait for the landing, disarm.

Control
-------
Every position update (LOCAL_POSITION_NED or ODOMETRY) with a strictly newer
vehicle timestamp runs one step of the outer law, with ``dt`` from the vehicle's
``time_boot_ms`` / ``time_usec``, and sends one SET_ATTITUDE_TARGET — all inside
the link's synchronous receive callback, so nothing waits for the event loop.
Stale or repeated telemetry is dropped: time never runs backwards.

Safety
------
Every setpoint passes :mod:`px4_smc.offboard.supervisor`. A watchdog (wall
clock) fires the failsafe when telemetry has been silent for
``limits.telemetry_timeout_s``: attitude streaming stops and HOLD (or LAND) is
commanded. Leaving the geofence does the same. Cancellation (Ctrl-C) lands and
disarms. Every exit path ends in :meth:`OffboardNode._safe_exit`.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import math
import re
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from ..config import to_plain
from ..control.base import Setpoint
from ..control.yaw_reference import shaped_setpoint
from ..estimate import StateEstimate
from ..estimation.consistency import (PositionErrorState, VelocityBlend, VelocityBlendState, blend_velocity,
                                      correct_position)
from ..frames import quat_to_euler, quat_to_rotation
from ..io_util import clean_text
from ..link import command_long, heartbeat_loop, open_connection, set_message_interval, wait_heartbeat
from ..logs.node_log import CTL_KEYS as _CTL_KEYS
from ..logs.node_log import open_node_log
from ..scenarios import Scenario, reference
from . import px4
from .delay import DELAY_COMPENSATION_MODES, DelayCompensator
from .laws import control_step
from .profile import VehicleProfile
from .supervisor import FLAG_ON_GROUND, SafetyLimits, inside_geofence, supervise_attitude, supervise_position
from .telemetry_gaps import GapMonitor, GapWatch

__all__ = ["NodeConfig", "FlightRecord", "FlightResult", "OffboardNode", "fly", "UNUSED_STREAMS"]

logger = logging.getLogger("px4_smc.offboard")

#: Telemetry the node does not need from a vehicle that streams ATTITUDE_QUATERNION: PX4's default
#: onboard-link streams it never reads, ATTITUDE (its fallback attitude source) and HIGHRES_IMU
#: (requested for PX4, read by nothing in the node).
UNUSED_STREAMS = ("GLOBAL_POSITION_INT", "ODOMETRY", "ALTITUDE", "ATTITUDE_TARGET", "SERVO_OUTPUT_RAW",
                  "TIMESYNC", "GPS_RAW_INT", "SYS_STATUS", "SCALED_PRESSURE", "DEBUG_VECT", "ATTITUDE",
                  "HIGHRES_IMU")

PREFLIGHT, STARTING, FLYING, LANDING, FAILSAFE, DONE = "preflight", "starting", "flying", "landing", "failsafe", "done"

ORIGINS = ("takeoff", "local")
YAW_LAWS = ("controller", "px4")
#: Pre-flight estimates averaged for the take-off point (0.5 s at 100 Hz).
REST_SAMPLES = 50
#: STATUSTEXTs kept to explain a stop in PX4's own words, and how far back (wall s) they count.
PX4_TEXTS_KEPT, PX4_TEXT_WINDOW_S = 8, 3.0
#: After a stop the node waits this long (wall s) for PX4's STATUSTEXTs about it.
PX4_TEXT_GRACE_S = 0.3
#: PX4 sets HEARTBEAT.system_status to CRITICAL while a failsafe is active, EMERGENCY beyond.
_FAILSAFE_STATES = (mavlink.MAV_STATE_CRITICAL, mavlink.MAV_STATE_EMERGENCY)


@dataclass(frozen=True)
class NodeConfig:
    """How the node connects and what it asks for.

    Attributes
    ----------
    url : str
        MAVLink URL (see :mod:`px4_smc.link.url`), e.g. ``udpin://127.0.0.1:14540``
        for PX4 SITL's offboard port (loopback by default: ``0.0.0.0`` is a choice).
    target : (int, int)
        Autopilot system and component id; 0 = take them from the first HEARTBEAT.
    source : (int, int)
        Our ids (MAVSDK's defaults 245/190 are an onboard computer).
    telemetry_rate_hz : float
        Rate requested for ATTITUDE_QUATERNION, the position message and HIGHRES_IMU.
    position_source : {"local_position", "odometry"}
    preflight_s : float
        Vehicle time of setpoint streaming before OFFBOARD is requested (s).
    connect_timeout_s, command_timeout_s, land_timeout_s : float
        Wall-clock bounds (s).
    dt_max_s : float
        Longest dt handed to the law; larger telemetry gaps are clipped to it (s).
    max_time_jump_s : float
        Telemetry stamped more than this ahead of the last accepted sample is dropped
        (``stats["time_jumps"]``): one forged or corrupt timestamp (2^32 - 1 ms) would
        otherwise end the scenario and make every genuine sample after it look stale.
        A genuine gap that long has fired the telemetry watchdog anyway (s).
    log_path : str or None
        ULog the node writes (what it saw and sent).
    land : bool
        Land and disarm at the end of the scenario (else: HOLD).
    lockstep_answer : bool
        Answer every SYSTEM_TIME frame mark of a lockstep vehicle (the bundled fake
        vehicle) by re-sending the last setpoint stamped with the mark, also while
        landing; never during a failsafe. Off for PX4.
    signing : SigningConfig or None
        MAVLink 2 signing of the link (key from :func:`px4_smc.link.load_signing_key`):
        outgoing frames signed, unsigned or wrongly signed telemetry rejected and counted
        (``stats["link"]["rx_unsigned_rejected"]``, ``rx_bad_signature``).
    stop_streams : tuple of str
        Telemetry the node does not read, asked off at start-up (SET_MESSAGE_INTERVAL 0 Hz) so
        that neither side spends time on it; empty (default) leaves the vehicle's streams as they
        are. ``px4-smc fly`` stops :data:`UNUSED_STREAMS` on the bundled lockstep fake vehicle.
    landing_telemetry_hz : float
        While the vehicle lands itself (AUTO.LAND at the end, which the node only watches), ask the
        attitude and position streams down to this rate (Hz; 0, the default: leave them). ``px4-smc
        fly`` asks 10 Hz of the bundled lockstep fake vehicle, whose frames then lengthen to match
        (:meth:`sitl.vehicle.FakeVehicle.frame_length`): the same landing in a tenth of the round trips.
    gc_after_send : bool
        While flying, CPython's automatic garbage collection is off and the young
        generations are collected right after a setpoint has gone out (when enough
        objects have piled up), so that no collection pause falls between a telemetry
        update and its setpoint. The previous GC state is restored at exit.
    delay_compensation : {"off", "auto"}
        ``auto``: estimate the telemetry's age and the setpoint's way back (TIMESYNC at
        ``timesync_rate_hz``, else the running minimum of arrival - stamp) and predict the
        position and velocity forward over that round trip, with the node's own recent
        setpoints' accelerations, before the law runs (:mod:`px4_smc.offboard.delay`).
        The law's logged inputs (``offboard_law_io``) are the predicted ones, so replay
        stays exact; the recorded estimate is the measured one. ``off`` (default): the law
        sees the telemetry as it is. Meant for a real-time link, not for lockstep.
    timesync_rate_hz : float
        TIMESYNC requests per second with ``delay_compensation="auto"``.
    origin : {"takeoff", "local"}
        ``takeoff`` (default): the scenario's positions are relative to where the vehicle rests
        before take-off (the mean of its last :data:`REST_SAMPLES` pre-flight estimates), as the
        paper's "rise 0 -> 20 m" means; PX4's local frame need not start there (SIH at rest read
        z = -0.35 m: a reference 0.35 m below the vehicle cut the thrust on the ground).
        ``local``: the scenario in PX4's local frame as it is.
    liftoff_height_m : float
        The ground phase (level attitude, the law from its initial state: ``control_step``'s
        ``on_ground``) lasts until the estimate has risen this far above the take-off point (m).
        PX4's land detector is no guide: it reports take-off as soon as the thrust nears hover,
        on the ground. 0 disables the ground phase.
    yaw_law : {"controller", "px4"}
        ``controller`` (default): when the node is given a yaw reference (the SMC's yaw law on a
        model of the vehicle's yaw axis, :class:`~px4_smc.control.yaw_reference.YawReference`),
        the attitude setpoint carries that model's yaw and, as ``body_yaw_rate``, its yaw rate
        (PX4's ``yaw_sp_move_rate`` feed-forward; with the profile's ``yaw_rate_lead_s``, plus that times
        the model's acceleration); ``px4``: the scenario's yaw as it is, to PX4's
        own yaw loop. Laws without a yaw reference (the PIDs) always do the latter.
    yaw_feedforward : bool
        Also send the yaw reference's rate as ``body_yaw_rate`` (PX4's yaw-rate feed-forward; default).
        PX4's P-only yaw loop lags a shaped yaw by its rate / MC_YAW_P: without the feed-forward no
        yaw reference settles a 90 deg step on jMAVSim in under 3.16 s (scripts/tune_yaw_reference.py);
        with it and the PX4 gain files' a4, k7 (tuned for it) 2.42 s at 1.7 % on the calibrated fake, and
        with jmavsim_iris's yaw authority and rate lead 2.12 s at 0.0 % (PX4 SITL: 2.10 s at 0.24 %).
    velocity_blend_s : float or None
        None (default): the vehicle profile's ``velocity_blend_s`` (PX4 profiles: on; the paper
        profile: off). > 0: the law sees the estimate's velocity with its slow offset from the position's own rate
        of change removed, over this time constant (s) (:mod:`px4_smc.estimation.consistency`:
        EKF2's output velocity and position disagree for seconds after a manoeuvre). 0: the
        velocity as reported. Logged inputs (``offboard_law_io``) are the blended ones.
    position_correction : bool or None
        None (default): on when the vehicle profile models EKF2's position error
        (``ekf_position_error.active``: jmavsim_iris). On: the law sees the estimate's north and east
        with that error added back (:func:`~px4_smc.estimation.consistency.correct_position`), before
        the velocity blend, which then takes the velocity's slow content from the corrected position.
        On jMAVSim EKF2 puts the vehicle 0.5 m short at the end of the paper's 4 m dash (its GPS is
        200 ms late where EKF2_GPS_DELAY says 110 ms); the law brakes on that and the vehicle wanders
        where the estimate does not show it (docs/px4-sitl.md). Off: as reported.
    gap_watch : GapWatch or None
        When the position samples come with long gaps (:mod:`px4_smc.offboard.telemetry_gaps`:
        more than 30 % of the last second of vehicle time in gaps over 50 ms), the law's held commands
        are no longer what it was tuned for (the fake vehicle's jMAVSim airframe swings out at 6 Hz):
        the node sends the scenario's reference as position setpoints, which PX4's own position
        controller flies on its onboard estimate at full rate, and hands back to the law, re-started
        from its initial state (a logged ``dt`` of 0), after a second without such a gap. Both
        switches are events; ``stats["fallback_s"]`` is the vehicle time PX4 flew. None: never
        (attitude mode only).
    """

    url: str = "udpin://127.0.0.1:14540"
    target: tuple[int, int] = (1, 1)
    source: tuple[int, int] = (245, 190)
    telemetry_rate_hz: float = 100.0
    position_source: str = "local_position"
    preflight_s: float = 1.2
    connect_timeout_s: float = 10.0
    command_timeout_s: float = 0.5
    land_timeout_s: float = 60.0
    dt_max_s: float = 0.1
    max_time_jump_s: float = 5.0
    log_path: str | None = None
    land: bool = True
    lockstep_answer: bool = False
    signing: Any = None
    stop_streams: tuple[str, ...] = ()
    landing_telemetry_hz: float = 0.0
    gc_after_send: bool = True
    delay_compensation: str = "off"
    timesync_rate_hz: float = 10.0
    origin: str = "takeoff"
    liftoff_height_m: float = 0.3
    yaw_law: str = "controller"
    yaw_feedforward: bool = True
    velocity_blend_s: float | None = None
    position_correction: bool | None = None
    gap_watch: GapWatch | None = GapWatch()

    def __post_init__(self):
        if self.delay_compensation not in DELAY_COMPENSATION_MODES:
            raise ValueError(f"delay_compensation: expected one of {', '.join(DELAY_COMPENSATION_MODES)}, "
                             f"got {self.delay_compensation!r}")
        if self.origin not in ORIGINS:
            raise ValueError(f"origin: expected one of {', '.join(ORIGINS)}, got {self.origin!r}")
        if self.yaw_law not in YAW_LAWS:
            raise ValueError(f"yaw_law: expected one of {', '.join(YAW_LAWS)}, got {self.yaw_law!r}")
        if not (math.isfinite(self.liftoff_height_m) and self.liftoff_height_m >= 0.0):
            raise ValueError(f"liftoff_height_m: expected a height >= 0, got {self.liftoff_height_m!r}")
        if not (math.isfinite(self.landing_telemetry_hz) and self.landing_telemetry_hz >= 0.0):
            raise ValueError(f"landing_telemetry_hz: expected a rate >= 0 (0: unchanged), "
                             f"got {self.landing_telemetry_hz!r}")


@dataclass(repr=False)
class FlightRecord:
    """What the node saw and sent at each control step (scenario time base)."""

    def __repr__(self) -> str:
        # short: asyncio.run's signal.getsignal() formats the main task's repr, with its result (this
        # record) in it, twice at exit; the full 6000-row repr took 0.3 s each time
        return f"FlightRecord({len(self.t)} steps)"

    t: list = field(default_factory=list)
    position: list = field(default_factory=list)
    velocity: list = field(default_factory=list)
    euler: list = field(default_factory=list)
    setpoint: list = field(default_factory=list)
    sent: list = field(default_factory=list)
    outputs: dict = field(default_factory=dict)
    latency_ns: list = field(default_factory=list)
    arrival_ns: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The record as numpy arrays (t (N,), position (N,3), euler (N,3), setpoint (N,4), sent (N,5))."""
        n = len(self.t)
        out = {
            "t": np.asarray(self.t, dtype=float),
            "position": np.asarray(self.position, dtype=float).reshape(n, 3),
            "velocity": np.asarray(self.velocity, dtype=float).reshape(n, 3),
            "euler": np.asarray(self.euler, dtype=float).reshape(n, 3),
            "setpoint": np.asarray(self.setpoint, dtype=float).reshape(n, 4),
            "sent": np.asarray(self.sent, dtype=float).reshape(n, -1) if n else np.zeros((0, 5)),
            "latency_ns": np.asarray(self.latency_ns, dtype=float),
            "arrival_ns": np.asarray(self.arrival_ns, dtype=np.int64),
        }
        return out


@dataclass
class FlightResult:
    """How a flight ended.

    Attributes
    ----------
    completed : bool
        The whole scenario was flown.
    reason : str
        Why the node stopped (``completed``, ``telemetry silent ...``, ``geofence ...``, ``cancelled``).
    record : FlightRecord
    events : list of (float, str)
        Wall-clock (loop time, s) stamped events: phases, failsafes, commands.
    failsafe_at : float or None
        Loop time the failsafe fired (s).
    last_telemetry_at : float or None
        Loop time of the last accepted telemetry (s).
    final_mode : str
        The vehicle's last reported mode.
    armed : bool
        The vehicle's last reported arming state.
    params : dict
        Parameters read from the vehicle.
    stats : dict
        Link counters, dropped telemetry, supervisor corrections.
    """

    completed: bool
    reason: str
    record: FlightRecord
    events: list
    failsafe_at: float | None
    last_telemetry_at: float | None
    final_mode: str
    armed: bool
    params: dict
    stats: dict


class OffboardNode:
    """One flight of one scenario over one MAVLink link.

    Parameters
    ----------
    config : NodeConfig
    scenario : Scenario
    profile : VehicleProfile
    limits : SafetyLimits
    law : PositionLaw or None
        The outer loop (None with ``mode="position"``).
    gravity : float
        m/s^2.
    mode : {"attitude", "position"}
        ``attitude``: SET_ATTITUDE_TARGET from ``law``; ``position``:
        SET_POSITION_TARGET_LOCAL_NED of the scenario (PX4's own position control).
    controller_name : str
        For logs and results.
    yaw_reference : YawReference or None
        The controller's yaw law on a model of the yaw axis (see ``NodeConfig.yaw_law``).
    """

    def __init__(self, config: NodeConfig, scenario: Scenario, profile: VehicleProfile, limits: SafetyLimits,
                 law: Any = None, *, gravity: float = 9.81, mode: str = "attitude", controller_name: str = "smc",
                 yaw_reference: Any = None):
        if mode not in ("attitude", "position"):
            raise ValueError("mode: expected attitude or position")
        if mode == "attitude" and law is None:
            raise ValueError("an attitude-mode node needs a position law")
        self.config = config
        self.scenario = scenario
        self.profile = profile
        self.limits = limits
        self.law = law
        self.gravity = gravity
        self.mode = mode
        self.controller_name = controller_name
        self.phase = PREFLIGHT
        self.reason = ""
        self.record = FlightRecord()
        self.events: list[tuple[float, str]] = []
        self.params: dict[str, float] = {}
        self.stats = {"telemetry_dropped": 0, "steps": 0, "supervisor_flags": 0, "preflight_sent": 0,
                      "time_jumps": 0, "fallbacks": 0, "fallback_s": 0.0}
        self._conn = None
        self._target = config.target
        self._loop: asyncio.AbstractEventLoop | None = None
        self._law_state = law.initial_state() if law is not None else None
        self._full_thrust = profile.full_thrust(gravity)
        # telemetry cache
        self._att: tuple[float, tuple, tuple] | None = None  # (t, euler, rates)
        self._t_last: float | None = None
        self._t0: float | None = None
        self._t_preflight0: float | None = None
        self._last_telemetry_wall: float | None = None
        self._hb_armed = False
        self._hb_mode = 0
        self._hb_seen = asyncio.Event()
        self._landed_state = mavlink.MAV_LANDED_STATE_UNDEFINED
        self._first_estimate = asyncio.Event()
        self._preflight_ready = asyncio.Event()
        self._finished = asyncio.Event()
        self._failsafe_at: float | None = None
        self._log = None
        self._topics: dict[str, Any] = {}
        self._out_keys: tuple[str, ...] = ()
        self._background: set[asyncio.Task] = set()
        self._last_est: StateEstimate | None = None
        self._last_sp: tuple | None = None  # ("att", q, thrust) or ("pos", position, velocity, yaw)
        self._last_stamp_ms = -1
        self._gc_was_enabled: bool | None = None  # set while the node holds the collector
        self._delay: DelayCompensator | None = None
        self._rest: deque = deque(maxlen=REST_SAMPLES)
        self._origin = (0.0, 0.0, 0.0)
        self._airborne = config.liftoff_height_m <= 0.0
        self._px4_texts: deque = deque(maxlen=PX4_TEXTS_KEPT)  # (wall, severity, text)
        self._stop_at: float | None = None
        tau = profile.velocity_blend_s if config.velocity_blend_s is None else config.velocity_blend_s
        self._vblend = VelocityBlend(tau_s=tau) if tau > 0 else None
        self._vblend_state = VelocityBlendState()
        pem = profile.ekf_position_error
        on = pem.active if config.position_correction is None else config.position_correction
        self._pos_model = pem if (on and pem.active) else None
        self._pos_state = PositionErrorState()
        self._yaw_ref = yaw_reference if (config.yaw_law == "controller" and mode == "attitude") else None
        self._yaw_state = None
        self._gaps = GapMonitor(config.gap_watch) if (config.gap_watch is not None and mode == "attitude") else None
        self._fallback_since: float | None = None  # scenario time PX4's position controller took over

    # ------------------------------------------------------------------ public
    async def run(self) -> FlightResult:
        """Connect, start up, fly the scenario, land; always end in a safe mode.

        Returns
        -------
        FlightResult

        Raises
        ------
        TimeoutError
            No HEARTBEAT (or no telemetry) from the autopilot within ``connect_timeout_s``.
        """
        cfg = self.config
        self._loop = asyncio.get_running_loop()
        accept = self._target if self._target[0] else None
        self._conn = conn = await open_connection(cfg.url, source_system=cfg.source[0],
                                                  source_component=cfg.source[1], accept_from=accept,
                                                  signing=cfg.signing)
        hb_task = asyncio.create_task(heartbeat_loop(conn, period=1.0))
        watchdog = None
        removers = []
        try:
            hb = await wait_heartbeat(conn, timeout=cfg.connect_timeout_s,
                                      from_system=self._target[0] or None, from_component=self._target[1] or None)
            self._target = (hb.get_srcSystem(), hb.get_srcComponent())
            conn.accept_only(self._target)  # from now on: only the autopilot
            self._event(f"autopilot {self._target[0]}/{self._target[1]} found ({px4.mode_name(hb.custom_mode)})")
            self._on_heartbeat(hb)
            removers += [conn.add_listener(self._on_heartbeat, "HEARTBEAT"),
                         conn.add_listener(self._on_attitude_quaternion, "ATTITUDE_QUATERNION"),
                         conn.add_listener(self._on_attitude, "ATTITUDE"),
                         conn.add_listener(self._on_ext_state, "EXTENDED_SYS_STATE"),
                         conn.add_listener(self._on_statustext, "STATUSTEXT"),
                         conn.add_listener(self._on_system_time, "SYSTEM_TIME")]
            if cfg.position_source == "odometry":
                removers.append(conn.add_listener(self._on_odometry, "ODOMETRY"))
            else:
                removers.append(conn.add_listener(self._on_local_position, "LOCAL_POSITION_NED"))
            boot = asyncio.create_task(self._bootstrap())
            try:
                await self._request_streams()
                await self._read_params()
                if cfg.delay_compensation == "auto" and self.mode == "attitude":
                    self._delay = DelayCompensator(self.profile.vehicle.mass, self._full_thrust, self.gravity,
                                                   sample_period_s=1.0 / cfg.telemetry_rate_hz)
                    removers.append(conn.add_listener(self._on_timesync, "TIMESYNC"))
                    self._spawn(self._timesync_loop())
                async with asyncio.timeout(cfg.connect_timeout_s):
                    await self._first_estimate.wait()
            finally:
                boot.cancel()
            self._open_log()
            watchdog = asyncio.create_task(self._watchdog())
            await self._wait_or_finished(self._preflight_ready.wait())
            if not self._finished.is_set():
                await self._start_offboard()
            if not self._finished.is_set():
                await self._finished.wait()
        except asyncio.CancelledError:
            self.reason = self.reason or "cancelled"
            self._event("cancelled: landing and disarming")
            # finish the clean-up below even though we were cancelled
            with contextlib.suppress(asyncio.CancelledError):
                await asyncio.shield(self._safe_exit())
            raise
        except BaseException as exc:
            self.reason = self.reason or f"error: {exc!r}"
            self._event(self.reason)
            with contextlib.suppress(Exception):
                await self._safe_exit()
            raise
        else:
            await self._safe_exit()
        finally:
            if watchdog is not None:
                watchdog.cancel()
            for r in removers:
                r()
            for t in list(self._background):
                t.cancel()
            hb_task.cancel()
            self._gc_release()
            self._close_log()
            await conn.aclose()
        return self.result()

    # ----------------------------------------------------- garbage collection
    #: Young objects (generation 0 count) that trigger a collection after a send.
    GC_YOUNG = 2000

    def _gc_hold(self) -> None:
        """Automatic collection off for the flight (see ``NodeConfig.gc_after_send``)."""
        if self.config.gc_after_send and self._gc_was_enabled is None:
            self._gc_was_enabled = gc.isenabled()
            gc.disable()

    def _gc_release(self) -> None:
        if self._gc_was_enabled is not None:
            if self._gc_was_enabled:
                gc.enable()
            self._gc_was_enabled = None

    def _gc_after_send(self) -> None:
        """The collections automatic GC would have made, now that the setpoint is out."""
        if self._gc_was_enabled is not None:
            young, middle, _ = gc.get_count()
            if young >= self.GC_YOUNG:
                gc.collect(1 if middle >= 10 else 0)

    def result(self) -> FlightResult:
        """The flight so far as a :class:`FlightResult`."""
        stats = dict(self.stats)
        if self._fallback_since is not None and self.record.t:  # still on PX4's position controller
            stats["fallback_s"] += self.record.t[-1] - self._fallback_since
        if self._conn is not None:
            stats["link"] = self._conn.stats.as_dict()
        return FlightResult(
            completed=self.reason == "completed", reason=self.reason, record=self.record, events=list(self.events),
            failsafe_at=self._failsafe_at, last_telemetry_at=self._last_telemetry_wall,
            final_mode=px4.mode_name(self._hb_mode), armed=self._hb_armed, params=dict(self.params), stats=stats)

    def stop(self, reason: str = "stopped") -> None:
        """Ask the node to end the flight now (it then lands and disarms)."""
        if not self._finished.is_set():
            self.reason = self.reason or reason
            self._finish()

    # --------------------------------------------------------------- start-up
    @property
    def _position_stream(self) -> str:
        """The message the node takes its position from."""
        return "ODOMETRY" if self.config.position_source == "odometry" else "LOCAL_POSITION_NED"

    async def _request_streams(self) -> None:
        rate, pos = self.config.telemetry_rate_hz, self._position_stream
        stop = self.config.stop_streams
        needed = {"ATTITUDE_QUATERNION", pos, "EXTENDED_SYS_STATE", "HEARTBEAT", "SYSTEM_TIME", "STATUSTEXT"}
        wanted = tuple((name, hz) for name, hz in (("ATTITUDE_QUATERNION", rate), (pos, rate),
                                                   ("HIGHRES_IMU", rate), ("EXTENDED_SYS_STATE", 5.0))
                       if name in needed or name not in stop)
        wanted += tuple((name, 0.0) for name in stop if name not in needed)
        await self._ask_rates(wanted)

    async def _ask_rates(self, wanted) -> None:
        """SET_MESSAGE_INTERVAL for each (stream, Hz) of ``wanted``, at once; each ack an event."""
        acks = await asyncio.gather(*(set_message_interval(self._conn, self._target, name, hz,
                                                           timeout=self.config.command_timeout_s)
                                      for name, hz in wanted))
        for (name, hz), ack in zip(wanted, acks):
            res = "no ack" if ack is None else mavlink.enums["MAV_RESULT"][ack.result].name
            self._event(f"SET_MESSAGE_INTERVAL {name} {hz:g} Hz: {res}")

    async def _read_params(self) -> None:
        names = list(dict.fromkeys(n for n in ("MPC_THR_HOVER", "COM_OF_LOSS_T", self.profile.hover_param) if n))
        for name in names:
            val = await self.read_param(name)
            if val is not None:
                self.params[name] = val
        hp = self.profile.hover_param
        if hp and hp in self.params:
            self.profile = self.profile.with_hover(self.params[hp])
            self._event(f"{hp} = {self.params[hp]:.4g}")
        elif hp:
            self._event(f"{hp} not read: using the profile's {self.profile.hover_thrust:.4g}")
        self._full_thrust = self.profile.full_thrust(self.gravity)

    async def read_param(self, name: str, retries: int = 3) -> float | None:
        """PARAM_REQUEST_READ ``name``; its value, or None when the vehicle does not answer."""
        conn = self._conn
        q = conn.subscribe("PARAM_VALUE", maxsize=64)
        pid = px4.param_id(name)
        try:
            for _ in range(retries):
                conn.send(conn.mav.param_request_read_encode(self._target[0], self._target[1], pid, -1))
                deadline = self._loop.time() + self.config.command_timeout_s
                while (rem := deadline - self._loop.time()) > 0:
                    try:
                        msg = await asyncio.wait_for(q.get(), rem)
                    except TimeoutError:
                        break
                    got = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
                    if got.rstrip("\x00") == name:
                        return px4.param_value(msg)
            return None
        finally:
            conn.unsubscribe(q)

    async def _start_offboard(self) -> None:
        ack = await self._set_mode(px4.MODE_OFFBOARD)
        self._event(f"DO_SET_MODE OFFBOARD: {ack}")
        if not await self._wait_until(lambda: px4.split_custom_mode(self._hb_mode) == px4.MODE_OFFBOARD, 5.0):
            self._fail("vehicle did not enter OFFBOARD")
            return
        ack = await command_long(self._conn, self._target, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,),
                                 timeout=self.config.command_timeout_s)
        self._event(f"ARM: {self._ack_name(ack)}")
        if not await self._wait_until(lambda: self._hb_armed, 5.0):
            self._fail("vehicle did not arm")
            return
        self._gc_hold()
        self.phase = FLYING
        self._event("flying")

    async def _set_mode(self, mode: tuple[int, int]) -> str:
        ack = await command_long(self._conn, self._target, mavlink.MAV_CMD_DO_SET_MODE,
                                 (float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode[0]), float(mode[1])),
                                 timeout=self.config.command_timeout_s)
        return self._ack_name(ack)

    @staticmethod
    def _ack_name(ack) -> str:
        return "no ack" if ack is None else mavlink.enums["MAV_RESULT"][ack.result].name

    async def _wait_until(self, cond, timeout: float, *, abort_on_finish: bool = True) -> bool:
        deadline = self._loop.time() + timeout
        while not cond():
            if (abort_on_finish and self._finished.is_set()) or self._loop.time() > deadline:
                return cond()
            await asyncio.sleep(0.005)
        return True

    async def _wait_or_finished(self, aw) -> None:
        t1 = asyncio.ensure_future(aw)
        t2 = asyncio.ensure_future(self._finished.wait())
        try:
            await asyncio.wait({t1, t2}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            t1.cancel()
            t2.cancel()

    async def _bootstrap(self) -> None:
        """Level, zero-thrust setpoints at 20 Hz (wall) until the first estimate.

        A lockstep vehicle holds its clock (and its telemetry) until the first
        setpoint; a disarmed PX4 ignores them.
        """
        conn = self._conn
        while not self._first_estimate.is_set():
            att = supervise_attitude(0.0, 0.0, 0.0, 0.0, self.limits)
            self._send_att(0, att.q, att.thrust)
            await asyncio.sleep(0.05)

    def _send_att(self, stamp_ms: int, q, thrust: float, yaw_rate: float | None = None) -> None:
        """SET_ATTITUDE_TARGET; with ``yaw_rate`` (rad/s) as PX4's yaw-rate feed-forward (body_yaw_rate)."""
        conn = self._conn
        if yaw_rate is None or not math.isfinite(yaw_rate):
            mask, yaw_rate = px4.ATTITUDE_TYPE_MASK, 0.0
        else:
            mask = px4.ATTITUDE_TYPE_MASK_YAW_RATE
        conn.send(conn.mav.set_attitude_target_encode(stamp_ms & 0xFFFFFFFF, self._target[0], self._target[1],
                                                      mask, q, 0.0, 0.0, yaw_rate, thrust))
        self._last_sp = ("att", q, thrust, yaw_rate if mask == px4.ATTITUDE_TYPE_MASK_YAW_RATE else None)
        if stamp_ms > self._last_stamp_ms:
            self._last_stamp_ms = stamp_ms

    def _send_pos(self, stamp_ms: int, position, velocity, yaw: float) -> None:
        conn = self._conn
        conn.send(conn.mav.set_position_target_local_ned_encode(
            stamp_ms & 0xFFFFFFFF, self._target[0], self._target[1], mavlink.MAV_FRAME_LOCAL_NED,
            px4.POSITION_TYPE_MASK, *position, *velocity, 0.0, 0.0, 0.0, yaw, 0.0))
        self._last_sp = ("pos", position, velocity, yaw)
        if stamp_ms > self._last_stamp_ms:
            self._last_stamp_ms = stamp_ms

    def _on_system_time(self, msg) -> None:
        """Lockstep: answer the frame mark with the last setpoint (never in a failsafe)."""
        if not self.config.lockstep_answer or self.phase in (FAILSAFE, DONE) or self._last_sp is None:
            return
        mark = msg.time_boot_ms
        if mark <= self._last_stamp_ms:
            return
        sp = self._last_sp
        if sp[0] == "att":
            self._send_att(mark, sp[1], sp[2], sp[3])
        else:
            self._send_pos(mark, sp[1], sp[2], sp[3])

    # ----------------------------------------------------------------- safety
    async def _watchdog(self) -> None:
        loop = self._loop
        timeout = self.limits.telemetry_timeout_s
        period = min(0.02, timeout / 10)
        while self.phase not in (DONE, FAILSAFE, LANDING):
            await asyncio.sleep(period)
            last = self._last_telemetry_wall
            if last is not None and loop.time() - last > timeout:
                self._failsafe(f"telemetry silent for {loop.time() - last:.3f} s (limit {timeout:g} s)")
                return

    def _failsafe(self, why: str) -> None:
        """Stop sending attitude now and command HOLD/LAND (in the background)."""
        if self.phase in (FAILSAFE, DONE):
            return
        self.phase = FAILSAFE
        self._failsafe_at = self._loop.time()
        self.reason = self.reason or why
        self._event(f"FAILSAFE: {why}; commanding {self.limits.failsafe_action.upper()}")
        self._log_text("ERROR", f"failsafe: {why}")
        mode = px4.MODE_LAND if self.limits.failsafe_action == "land" else px4.MODE_HOLD
        # one immediate frame, then the retried command
        conn = self._conn
        conn.send(conn.mav.command_long_encode(self._target[0], self._target[1], mavlink.MAV_CMD_DO_SET_MODE, 0,
                                               float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode[0]),
                                               float(mode[1]), 0, 0, 0, 0))
        self._spawn(self._set_mode(mode))
        self._finish()

    def _fail(self, why: str) -> None:
        self.reason = self.reason or why
        self._event(why)
        self._finish()

    def _finish(self) -> None:
        self._finished.set()

    def _spawn(self, coro) -> None:
        task = asyncio.ensure_future(coro)
        self._background.add(task)
        task.add_done_callback(self._background.discard)

    async def _safe_exit(self) -> None:
        """Leave the vehicle in a safe mode: failsafe mode kept, else LAND, wait, disarm."""
        if self.phase == DONE:
            return
        if self.phase == FAILSAFE:
            # the failsafe already commanded HOLD/LAND; make sure it is acknowledged
            await asyncio.gather(*list(self._background), return_exceptions=True)
            if self._stop_at is not None:
                await asyncio.sleep(max(0.0, self._stop_at + PX4_TEXT_GRACE_S - self._loop.time()))
                words = self._px4_words()
                if words:
                    self.reason = f"{self.reason} (PX4: {words})"
                    self._event(f"stopped by the vehicle: {self.reason}")
            self.phase = DONE
            return
        was = self.phase
        self.phase = LANDING  # stop streaming
        if not self._hb_armed and was == PREFLIGHT:
            self.phase = DONE
            return
        if not self.config.land:
            ack = await self._set_mode(px4.MODE_HOLD)
            self._event(f"HOLD: {ack}")
            self.phase = DONE
            return
        ack = await command_long(self._conn, self._target, mavlink.MAV_CMD_NAV_LAND, (),
                                 timeout=self.config.command_timeout_s)
        self._event(f"NAV_LAND: {self._ack_name(ack)}")
        if ack is None or ack.result != mavlink.MAV_RESULT_ACCEPTED:
            self._event(f"DO_SET_MODE AUTO.LAND: {await self._set_mode(px4.MODE_LAND)}")
        hz = self.config.landing_telemetry_hz
        if hz > 0.0:  # the node only watches the landing: less telemetry
            await self._ask_rates((("ATTITUDE_QUATERNION", hz), (self._position_stream, hz)))
        landed = await self._wait_until(
            lambda: not self._hb_armed or self._landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND,
            self.config.land_timeout_s, abort_on_finish=False)
        if landed and self._hb_armed:
            ack = await command_long(self._conn, self._target, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0.0,),
                                     timeout=self.config.command_timeout_s)
            self._event(f"DISARM: {self._ack_name(ack)}")
            await self._wait_until(lambda: not self._hb_armed, 2.0, abort_on_finish=False)
        elif not landed:
            self._event("not landed within land_timeout_s: left in AUTO.LAND")
        self._event(f"exit: mode {px4.mode_name(self._hb_mode)}, armed {self._hb_armed}")
        self.phase = DONE

    # -------------------------------------------------------------- listeners
    def _on_heartbeat(self, msg) -> None:
        if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            return
        changed = (px4.is_armed(msg), msg.custom_mode) != (self._hb_armed, self._hb_mode)
        self._hb_armed = px4.is_armed(msg)
        self._hb_mode = msg.custom_mode
        if changed:
            self._log_status()
        if self.phase != FLYING:
            return
        # PX4 took over (its own failsafe, RC override, a GCS) or gave up: stop fighting it, at once
        if not self._hb_armed:
            self._vehicle_stopped("vehicle disarmed")
        elif px4.split_custom_mode(msg.custom_mode) != px4.MODE_OFFBOARD:
            self._vehicle_stopped(f"vehicle left OFFBOARD ({px4.mode_name(msg.custom_mode)})")
        elif msg.system_status in _FAILSAFE_STATES:
            state = mavlink.enums["MAV_STATE"][msg.system_status].name
            self._vehicle_stopped(f"vehicle failsafe (HEARTBEAT system_status {state})")

    def _vehicle_stopped(self, why: str) -> None:
        """The vehicle ended the flight: stop the scenario now; PX4's own words join ``reason`` shortly."""
        if self.phase in (FAILSAFE, DONE):
            return
        self.phase = FAILSAFE
        self._failsafe_at = self._stop_at = self._loop.time()
        self.reason = self.reason or why
        self._event(f"STOP: {why}")
        self._log_text("ERROR", f"stop: {why}")
        self._finish()

    def _px4_words(self) -> str:
        """PX4's STATUSTEXTs around the stop (warnings and worse, and what speaks of a failure)."""
        if self._stop_at is None:
            return ""
        t0 = self._stop_at - PX4_TEXT_WINDOW_S
        keep = []
        for w, sev, text in self._px4_texts:
            if w >= t0 and (sev <= mavlink.MAV_SEVERITY_WARNING
                            or re.search(r"fail|disarm|land|abort|lost", text, re.IGNORECASE)):
                if text not in keep:
                    keep.append(text)
        return "; ".join(keep)

    def _on_timesync(self, msg) -> None:
        if self._delay is not None and msg.tc1 != 0:
            self._delay.on_timesync(msg.tc1, msg.ts1, time.perf_counter_ns())

    async def _timesync_loop(self) -> None:
        period = 1.0 / self.config.timesync_rate_hz
        conn = self._conn
        while self.phase != DONE and not self._finished.is_set():
            ts1 = self._delay.timesync_request(time.perf_counter_ns())
            conn.send(conn.mav.timesync_encode(0, ts1))
            await asyncio.sleep(period)

    def _on_ext_state(self, msg) -> None:
        self._landed_state = msg.landed_state

    def _on_statustext(self, msg) -> None:
        text = clean_text(msg.text)
        self._px4_texts.append((self._loop.time() if self._loop is not None else 0.0, msg.severity, text))
        self._event(f"vehicle: {text}")
        if self.phase == FLYING and re.search(r"failsafe activated", text, re.IGNORECASE):
            self._vehicle_stopped("vehicle failsafe")

    def _on_attitude_quaternion(self, msg) -> None:
        q = (msg.q1, msg.q2, msg.q3, msg.q4)
        if not all(math.isfinite(v) for v in q) or not (0.5 < sum(v * v for v in q) < 1.5):
            self.stats["telemetry_dropped"] += 1
            return
        rates = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        if not all(math.isfinite(v) for v in rates):
            self.stats["telemetry_dropped"] += 1
            return
        t = msg.time_boot_ms * 1e-3
        if not self._attitude_time_ok(t):
            self.stats["telemetry_dropped"] += 1
            return
        self._att = (t, quat_to_euler(q), rates)

    def _attitude_time_ok(self, t: float) -> bool:
        """A reordered (older) attitude never replaces a newer one; one from far ahead is not believed."""
        att = self._att
        return att is None or att[0] <= t <= att[0] + self.config.max_time_jump_s

    def _on_attitude(self, msg) -> None:
        t = msg.time_boot_ms * 1e-3
        if self._att is not None and self._att[0] >= t:
            return  # ATTITUDE_QUATERNION is the primary source
        e = (msg.roll, msg.pitch, msg.yaw)
        r = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        if all(math.isfinite(v) for v in (*e, *r)) and self._attitude_time_ok(t):
            self._att = (msg.time_boot_ms * 1e-3, e, r)

    def _on_local_position(self, msg) -> None:
        t0 = time.perf_counter_ns()
        self._on_position(msg.time_boot_ms * 1e-3, (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz), t0)

    def _on_odometry(self, msg) -> None:
        t0 = time.perf_counter_ns()
        q = msg.q
        t_att = msg.time_usec * 1e-6
        rates = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        q_ok = all(math.isfinite(v) for v in q) and 0.5 < sum(v * v for v in q) < 1.5
        if q_ok and all(math.isfinite(v) for v in rates) and self._attitude_time_ok(t_att):
            self._att = (t_att, quat_to_euler(q), rates)
        vel = (msg.vx, msg.vy, msg.vz)
        if msg.child_frame_id in (mavlink.MAV_FRAME_BODY_FRD, mavlink.MAV_FRAME_BODY_NED):
            if not q_ok:  # a body-frame velocity needs this message's own (valid) attitude
                self.stats["telemetry_dropped"] += 1
                return
            vel = tuple(float(v) for v in quat_to_rotation(np.asarray(q)) @ np.asarray(vel))
        self._on_position(msg.time_usec * 1e-6, (msg.x, msg.y, msg.z), vel, t0)

    def _on_position(self, t: float, pos, vel, t_arrival_ns: int) -> None:
        """One position update: the control step (runs inside the receive callback)."""
        if self.phase in (DONE,):
            return
        att = self._att
        if (att is None or not math.isfinite(t) or not all(math.isfinite(v) for v in (*pos, *vel))
                or (self._t_last is not None and t <= self._t_last)):
            self.stats["telemetry_dropped"] += 1
            return
        if self._t_last is not None and t - self._t_last > self.config.max_time_jump_s:
            self.stats["telemetry_dropped"] += 1
            self.stats["time_jumps"] += 1
            return
        dt = min(self.config.dt_max_s, t - self._t_last) if self._t_last is not None else 0.0
        self._t_last = t
        self._last_telemetry_wall = self._loop.time()
        est = StateEstimate(t=t, position=np.array(pos, dtype=float), velocity=np.array(vel, dtype=float),
                            euler=np.array(att[1], dtype=float), rates=np.array(att[2], dtype=float))
        self._last_est = est
        if not self._first_estimate.is_set():
            self._first_estimate.set()
        phase = self.phase
        if phase == PREFLIGHT or phase == STARTING:
            self._send_idle(est, t)
            return
        if phase != FLYING:
            return  # failsafe / landing: attitude streaming stopped
        if not inside_geofence(pos, self.limits):
            self._failsafe(f"geofence: position {tuple(round(p, 2) for p in pos)} outside the box")
            return
        if self._t0 is None:
            self._t0 = t
            dt = 0.0
            self._set_origin(est)
        ts = t - self._t0
        sc = self.scenario
        if ts >= sc.duration:
            self.reason = self.reason or "completed"
            self._event("scenario completed")
            self.phase = LANDING
            self._finish()
            return
        sp = reference(sc, ts)
        o = self._origin
        if o != (0.0, 0.0, 0.0):
            p = sp.position
            sp = Setpoint(position=(p[0] + o[0], p[1] + o[1], p[2] + o[2]), velocity=sp.velocity,
                          acceleration=sp.acceleration, yaw=sp.yaw, yaw_rate=sp.yaw_rate, yaw_accel=sp.yaw_accel)
        if not self._airborne and o[2] - float(est.position[2]) >= self.config.liftoff_height_m:
            self._airborne = True
            self._event(f"liftoff at {ts:.2f} s ({o[2] - float(est.position[2]):.2f} m above the take-off point)")
        if self._gaps is not None:
            verdict = self._gaps.update(t)
            if verdict == "thin":
                self._enter_fallback(ts, t)
            elif verdict == "recovered":
                self._leave_fallback(ts)
                dt = 0.0  # the law starts again from its initial state, as at the first step
        if self.mode == "position":
            self._step_position(est, sp, t, ts, t_arrival_ns)
        elif self._fallback_since is not None:
            self._condition(est, t)  # keep the estimate's filters on every sample
            self._step_position(est, sp, t, ts, t_arrival_ns)
        else:
            self._step_attitude(est, sp, t, ts, dt, t_arrival_ns)

    def _enter_fallback(self, ts: float, t: float) -> None:
        """Thin telemetry: PX4's position controller flies the reference (``NodeConfig.gap_watch``)."""
        self._fallback_since = ts
        self.stats["fallbacks"] += 1
        w = self._gaps.watch
        self._event(f"telemetry thin at {ts:.2f} s: {100 * self._gaps.share(t):.0f} % of the last "
                    f"{w.window_s:g} s in gaps over {1e3 * w.gap_s:.0f} ms; PX4's position controller flies the "
                    f"reference until it recovers")

    def _leave_fallback(self, ts: float) -> None:
        """Telemetry back: the law resumes from its initial state (a stale observer state would kick)."""
        self.stats["fallback_s"] += ts - self._fallback_since
        self._fallback_since = None
        self._law_state = self.law.initial_state()
        self._yaw_state = None
        if self._delay is not None:
            self._delay.forget_commands()
        self._event(f"telemetry recovered at {ts:.2f} s ({self._gaps.watch.recover_s:g} s without a long gap): "
                    f"the {self.controller_name} law resumes from its initial state")

    def _set_origin(self, est: StateEstimate) -> None:
        """The take-off point (``NodeConfig.origin``): the mean of the last pre-flight estimates."""
        if self.config.origin != "takeoff":
            return
        pts = list(self._rest) or [tuple(est.position)]
        o = tuple(float(sum(p[i] for p in pts) / len(pts)) for i in range(3))
        if all(math.isfinite(v) for v in o):
            self._origin = o
            self._event("take-off point (local NED) " + ", ".join(f"{v:+.3f}" for v in o) + " m: the scenario's origin")

    def _send_idle(self, est: StateEstimate, t: float) -> None:
        """Pre-flight proof of life: level, current yaw, zero thrust (or hold position)."""
        tb = int(t * 1000)
        self._rest.append(tuple(est.position))
        if self.mode == "position":
            sp = supervise_position(est.position, (0.0, 0.0, 0.0), float(est.euler[2]), self.limits,
                                    fallback_position=tuple(est.position))
            self._send_pos(tb, sp.position, sp.velocity, sp.yaw)
        else:
            att = supervise_attitude(0.0, 0.0, float(est.euler[2]), 0.0, self.limits)
            self._send_att(tb, att.q, att.thrust)
        self.stats["preflight_sent"] += 1
        if self._t_preflight0 is None:
            self._t_preflight0 = t
        if (not self._preflight_ready.is_set() and t - self._t_preflight0 >= self.config.preflight_s
                and self.stats["preflight_sent"] >= 10):
            self._preflight_ready.set()

    def _condition(self, est: StateEstimate, t: float) -> StateEstimate:
        """The estimate as the law sees it: EKF2's position error added back, then the velocity blend."""
        if self._pos_model is not None:  # EKF2's position error on a late GNSS, added back
            pos, self._pos_state = correct_position(self._pos_model, self._pos_state, t, est.position, est.velocity)
            est = StateEstimate(t=t, position=pos, velocity=est.velocity, euler=est.euler, rates=est.rates)
        if self._vblend is not None:
            vel, self._vblend_state = blend_velocity(self._vblend, self._vblend_state, t, est.position, est.velocity)
            est = StateEstimate(t=t, position=est.position, velocity=vel, euler=est.euler, rates=est.rates)
        return est

    def _step_attitude(self, est: StateEstimate, sp: Setpoint, t: float, ts: float, dt: float, t_arr: int) -> None:
        measured = est
        scenario_sp = sp
        yaw_rate_ff = None
        est = self._condition(est, t)
        if self._yaw_ref is not None:
            sp, self._yaw_state = shaped_setpoint(self._yaw_ref, self._yaw_state, sp, float(est.euler[2]), dt)
            yaw_rate_ff = sp.yaw_rate if self.config.yaw_feedforward else None
        dc = self._delay
        if dc is not None:
            pos, vel, h = dc.predict(t, t_arr, time.perf_counter_ns(), est.position, est.velocity)
            if dc.events:
                for text in dc.events:
                    self._event(text)
                dc.events.clear()
            est = StateEstimate(t=t, position=np.array(pos, dtype=float), velocity=np.array(vel, dtype=float),
                                euler=est.euler, rates=est.rates)
            self.stats["delay_horizon_s_sum"] = self.stats.get("delay_horizon_s_sum", 0.0) + h
            if self._log is not None:
                self._topics["dc"].write(int(t * 1e6), (h, *pos, *vel))
        res = control_step(self.law, self._law_state, est, sp, dt, vehicle=self.profile.vehicle,
                           full_thrust=self._full_thrust, limits=self.limits, on_ground=not self._airborne)
        self._law_state = res.state
        att = res.attitude
        self._send_att(int(t * 1000), att.q, att.thrust, yaw_rate_ff)
        if dc is not None:
            dc.on_command(time.perf_counter_ns(), att.q, att.thrust)
        lat = time.perf_counter_ns() - t_arr
        if att.flags & ~FLAG_ON_GROUND:
            self.stats["supervisor_flags"] += 1
        self._record(measured, scenario_sp, ts, (*att.euler, att.thrust, res.tau_thrust), res.outputs, lat, t, t_arr)
        if self._log is not None:
            tu = int(t * 1e6)
            self._topics["att"].write(tu, (*att.q, att.thrust, *att.euler, res.tau_thrust, res.thrust_raw, att.flags))
            # the law's inputs and outputs as double: `px4-smc replay --rerun` reproduces them bit for bit
            self._topics["io"].write(tu, (t, dt, *est.position, *est.velocity, *est.euler, *est.rates,
                                          *sp.position, *sp.velocity, *sp.acceleration, sp.yaw, sp.yaw_rate,
                                          sp.yaw_accel, *att.q, *att.euler, att.thrust, res.tau_thrust,
                                          res.thrust_raw, att.flags))
        self._gc_after_send()

    def _step_position(self, est: StateEstimate, sp: Setpoint, t: float, ts: float, t_arr: int) -> None:
        safe = supervise_position(sp.position, sp.velocity, sp.yaw, self.limits,
                                  fallback_position=tuple(est.position), fallback_yaw=float(est.euler[2]))
        self._send_pos(int(t * 1000), safe.position, safe.velocity, safe.yaw)
        lat = time.perf_counter_ns() - t_arr
        self._record(est, sp, ts, (math.nan, math.nan, safe.yaw, math.nan, math.nan), {}, lat, t, t_arr)
        self._gc_after_send()

    def _record(self, est, sp, ts, sent, outputs, lat, t, t_arr) -> None:
        r = self.record
        r.arrival_ns.append(t_arr)
        r.t.append(ts)
        r.position.append(est.position.tolist())  # plain floats: tuple() of an array makes numpy scalars
        r.velocity.append(est.velocity.tolist())
        r.euler.append(est.euler.tolist())
        r.setpoint.append((*sp.position, sp.yaw))
        r.sent.append(sent)
        r.latency_ns.append(lat)
        n = len(r.t)
        for k, v in outputs.items():
            arr = r.outputs.get(k)
            if arr is None:
                arr = r.outputs[k] = [math.nan] * (n - 1)
            arr.append(v)
        self.stats["steps"] = n
        if self._log is not None:
            tu = int(t * 1e6)
            tp = self._topics
            tp["est"].write(tu, (*est.position, *est.velocity, *est.euler, *est.rates))
            tp["sp"].write(tu, (ts, *sp.position, *sp.velocity, sp.yaw))
            tp["ctl"].write(tu, tuple(float(outputs.get(k, math.nan)) for k in _CTL_KEYS))
            tp["lat"].write(tu, (min(lat // 1000, 0xFFFFFFFF),))

    # -------------------------------------------------------------------- log
    def _open_log(self) -> None:
        path = self.config.log_path
        if not path:
            return
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        t0 = int((self._t_last or 0.0) * 1e6)
        keys = ["est", "sp", "att", "ctl", "lat", "status"]
        if self.mode == "attitude":
            keys.append("io")
            if self._delay is not None:
                keys.append("dc")
        # the schema (the node's topics and PX4's of the same quantities) is px4_smc.logs.node_log's
        w, self._topics = open_node_log(path, t0, info={
            "sys_name": "px4-smc offboard node", "controller": self.controller_name,
            "scenario": self.scenario.name, "vehicle_profile": self.profile.name}, parameters=self.params,
            topics=keys)
        if self.mode == "attitude":
            w.add_info("replay_setup", _replay_setup(self))
            if self._delay is not None:
                # offboard_law_io then holds the predicted state the law ran on (replay stays exact);
                # scoring reads the measured one (offboard_estimate)
                w.add_info("delay_compensation", self.config.delay_compensation)
        self._log = w
        self._log_status()
        for tw, text in self.events:
            self._log_text("INFO", text)

    def _log_status(self) -> None:
        """The autopilot's arming state and mode as last heard, at the last vehicle time seen."""
        if self._log is None or not self._hb_mode:  # 0: no HEARTBEAT heard yet
            return
        arming = 2 if self._hb_armed else 1  # vehicle_status ARMING_STATE_ARMED / _STANDBY
        with contextlib.suppress(Exception):
            self._topics["status"].write(int((self._t_last or 0.0) * 1e6), (arming, px4.nav_state(self._hb_mode)))

    def _log_text(self, level: str, text: str) -> None:
        if self._log is not None:
            with contextlib.suppress(Exception):
                self._log.log(level, text[:200], int((self._t_last or 0.0) * 1e6))

    def _close_log(self) -> None:
        if self._log is not None:
            with contextlib.suppress(Exception):
                self._log.close()
            self._log = None

    def _event(self, text: str) -> None:
        now = self._loop.time() if self._loop is not None else 0.0
        self.events.append((now, text))
        logger.info("%s", text)
        if self._log is not None:
            self._log_text("INFO", text)


def _replay_setup(node: OffboardNode) -> str:
    """JSON of what rebuilds the node's law and step exactly (info ``replay_setup`` of its ULog)."""
    import dataclasses
    import json

    law = node.law
    return json.dumps({
        "controller": node.controller_name,
        "law": f"{type(law).__module__}.{type(law).__qualname__}",
        "law_fields": to_plain(law),
        "profile": to_plain(node.profile),
        "full_thrust": node._full_thrust,
        "gravity": node.gravity,
        "limits": to_plain(node.limits),
        "dt_max_s": node.config.dt_max_s,
    }, default=lambda o: dataclasses.asdict(o) if dataclasses.is_dataclass(o) else str(o))


async def fly(config: NodeConfig, scenario: Scenario, profile: VehicleProfile, limits: SafetyLimits, law=None,
              **kw) -> FlightResult:
    """Fly one scenario with a new :class:`OffboardNode` (see its parameters)."""
    return await OffboardNode(config, scenario, profile, limits, law, **kw).run()

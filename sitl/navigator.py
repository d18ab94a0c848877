"""PX4's Mission mode (AUTO.MISSION) for the fake vehicle: feasibility checks and the flight of a plan.

Behaviour taken from PX4 main f2471861 (``navigator/mission_base.cpp``, ``mission.cpp``,
``mission_block.cpp``, ``MissionFeasibility/FeasibilityChecker.cpp``), multicopter only:

* feasibility (after each upload; a failure is said in a STATUSTEXT as PX4 words it, the
  upload is still acknowledged, and Mission mode is then refused): an unsupported command,
  a mission that starts with a landing while landed, a takeoff at or below home, a takeoff
  that is not the first position item;
* entering Mission mode below the next position item by more than NAV_MC_ALT_RAD climbs
  first ("Climb to X meters above home"), as a takeoff if landed; a finished mission starts
  again at item 0;
* NAV_WAYPOINT (and LOITER_TO_ALT / LOITER_TIME / LOITER_UNLIM, which hover there): fly the
  straight leg from where the last item left the vehicle at MPC_XY_CRUISE horizontally
  (DO_CHANGE_SPEED param2 replaces it) and at most MPC_Z_V_AUTO_UP / _DN vertically,
  accelerating and braking at MPC_ACC_HOR (MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX vertically) so
  that it stops at the item, yaw turned to the leg's bearing at MPC_YAWRAUTO_MAX (MPC_YAW_MODE
  0) or to the item's yaw; reached inside the item's acceptance radius (param2 if > 0, else
  NAV_ACC_RAD) horizontally and NAV_MC_ALT_RAD vertically, then held for param1 s;
* NAV_TAKEOFF: while landed a vertical climb at MPC_TKO_SPEED, reached by altitude alone (the
  altitude acceptance halved for a takeoff lower than NAV_MC_ALT_RAD); in the air a waypoint;
* NAV_LAND: fly to the item's position at the current altitude, then descend at
  MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below MPC_LAND_ALT2 (linear between),
  reached when landed ("Mission finished, landed"; the vehicle disarms after COM_DISARM_LAND);
* NAV_RETURN_TO_LAUNCH: the vehicle switches to Return mode;
* DO_* and camera items: done at once; NAV_DELAY waits param1 s; after the last item the
  vehicle hovers there ("Mission finished, loitering").

Each completed item is reported with MISSION_ITEM_REACHED and the current one with MISSION_CURRENT.
Not reproduced: DO_JUMP (skipped), geofence and the first-waypoint distance checks, PX4's jerk-limited
trajectory and corner cutting (legs are straight, with trapezoidal speed).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as M

from px4_smc.control.px4_position import Px4Trajectory
from px4_smc.model.sensors import geodetic_to_ned

__all__ = ["MissionMode", "FEASIBLE_COMMANDS", "check_feasibility"]

#: Commands FeasibilityChecker::checkMissionItemValidity accepts (PX4 NAV_CMD_* = MAV_CMD_* ids).
FEASIBLE_COMMANDS = frozenset(getattr(M, n) for n in (
    "MAV_CMD_NAV_WAYPOINT", "MAV_CMD_NAV_LOITER_UNLIM", "MAV_CMD_NAV_LOITER_TIME", "MAV_CMD_NAV_RETURN_TO_LAUNCH",
    "MAV_CMD_NAV_LAND", "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_LOITER_TO_ALT", "MAV_CMD_NAV_VTOL_TAKEOFF",
    "MAV_CMD_NAV_VTOL_LAND", "MAV_CMD_NAV_DELAY", "MAV_CMD_CONDITION_GATE", "MAV_CMD_DO_WINCH",
    "MAV_CMD_DO_GRIPPER", "MAV_CMD_DO_JUMP", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_DO_SET_HOME",
    "MAV_CMD_DO_LAND_START", "MAV_CMD_DO_TRIGGER_CONTROL", "MAV_CMD_DO_DIGICAM_CONTROL",
    "MAV_CMD_IMAGE_START_CAPTURE", "MAV_CMD_IMAGE_STOP_CAPTURE", "MAV_CMD_VIDEO_START_CAPTURE",
    "MAV_CMD_VIDEO_STOP_CAPTURE", "MAV_CMD_DO_CONTROL_VIDEO", "MAV_CMD_DO_MOUNT_CONFIGURE",
    "MAV_CMD_DO_MOUNT_CONTROL", "MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW", "MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE",
    "MAV_CMD_DO_SET_ACTUATOR", "MAV_CMD_DO_SET_ROI", "MAV_CMD_DO_SET_ROI_LOCATION",
    "MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET", "MAV_CMD_DO_SET_ROI_NONE", "MAV_CMD_DO_SET_CAM_TRIGG_DIST",
    "MAV_CMD_OBLIQUE_SURVEY", "MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL", "MAV_CMD_SET_CAMERA_MODE",
    "MAV_CMD_SET_CAMERA_SOURCE", "MAV_CMD_SET_CAMERA_ZOOM", "MAV_CMD_SET_CAMERA_FOCUS",
    "MAV_CMD_DO_VTOL_TRANSITION") if hasattr(M, n))
_WP, _TKO = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF
_LAND, _RTL = M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH
_HOVER_AT = frozenset((_WP, M.MAV_CMD_NAV_LOITER_UNLIM, M.MAV_CMD_NAV_LOITER_TIME, M.MAV_CMD_NAV_LOITER_TO_ALT,
                       M.MAV_CMD_NAV_VTOL_TAKEOFF))
_POSITION_ITEMS = _HOVER_AT | {_TKO, _LAND, M.MAV_CMD_NAV_VTOL_LAND}


def _us(seconds: float) -> int:
    """A hold or delay time (s) as us: NaN, negative -> 0; capped at a year (an inf made int() raise)."""
    return int(min(max(seconds, 0.0), 3.15e7) * 1e6) if seconds == seconds else 0


def check_feasibility(items, landed: bool, home_alt: float) -> str | None:
    """The first failing PX4 feasibility check of a multicopter mission, as PX4 words it; None if feasible.

    Parameters
    ----------
    items : sequence of MissionItem
    landed : bool
        The land detector's verdict now.
    home_alt : float
        Home altitude AMSL (m).
    """
    found_position = False
    for i, it in enumerate(items):
        if it.command not in FEASIBLE_COMMANDS:
            return f"Mission rejected: item {i + 1}: unsupported cmd: {it.command}"
        if i == 0 and it.command == _LAND and landed:
            return "Mission rejected: starts with landing"
        if it.command in (_TKO, M.MAV_CMD_NAV_VTOL_TAKEOFF):
            tko_alt = it.alt if it.alt_relative else it.alt - home_alt
            if tko_alt < 1.1920929e-07:  # FLT_EPSILON
                return "Mission rejected: Takeoff altitude below home altitude!"
            if found_position:
                return "Mission rejected: takeoff not first waypoint item"
        if it.has_position and it.command in _POSITION_ITEMS:
            found_position = True
    return None


class MissionMode:
    """The flight of the stored mission (one instance per vehicle; reads the core's parameters and estimate).

    Parameters
    ----------
    core : VehicleCore
        For its parameters, home, estimate, land detector, ``say``, ``_send`` and ``_set_mode``.
    protocol : MissionProtocol
        The stored plan and current item.
    """

    def __init__(self, core, protocol):
        self.core, self.proto = core, protocol
        self.valid = False
        self.failure: str | None = None
        self.finished = False
        self.reached: list[int] = []  # seq of every item reached, in order
        self._reached_repeats = 0
        self._phase = "idle"
        self._leg = None
        self._hold_until_us = 0
        self._speed = math.nan  # DO_CHANGE_SPEED (m/s); NaN: MPC_XY_CRUISE
        self._yaw_sp = math.nan
        self._item_yaw = math.nan
        self._land_xy = (0.0, 0.0)

    # ---------------------------------------------------------------- plan
    @property
    def items(self):
        return self.proto.plans[0]

    def home_alt(self) -> float:
        """Home altitude AMSL (m): the take-off point."""
        return self.core.geodetic(self.core.origin)[2]

    def plan_changed(self) -> None:
        """After an upload or clear: check the plan, restart it if flying it."""
        items = self.items
        self.finished = False
        self.reached = []
        if not items:
            self.valid, self.failure = False, None
            return
        self.failure = check_feasibility(items, self.core.landed, self.home_alt())
        self.valid = self.failure is None
        if self.failure:
            self.core.say(2, self.failure)
        if self.core.mode == "MISSION" and self.core.armed:
            self.activate()

    def can_run(self) -> bool:
        """Mission mode is available: a stored, feasible mission (PX4's auto_mission_missing)."""
        return bool(self.items) and self.valid

    def set_current(self, seq: int) -> None:
        self.finished = False
        if self.core.mode == "MISSION" and self.core.armed:
            self._start_item(seq)

    # ----------------------------------------------------------- geometry
    def _ned(self, it) -> tuple[float, float, float]:
        h = self.core.home
        alt = it.alt + self.home_alt() if it.alt_relative else it.alt
        return geodetic_to_ned(it.lat, it.lon, alt, h.lat, h.lon, h.alt)

    def _pos(self):
        return self.core.est.position

    # ---------------------------------------------------------- execution
    def activate(self) -> None:
        """Entering Mission mode (armed): restart a finished mission, climb first if below the next item."""
        if not self.can_run():
            self._phase = "idle"
            return
        if self.finished or self.proto.current_seq >= len(self.items):
            self.proto.current_seq = 0
            self.finished = False
        self._speed = math.nan
        seq = self.proto.current_seq
        nxt = next((it for it in self.items[seq:] if it.has_position and it.command in _POSITION_ITEMS), None)
        P = self.core.params
        if nxt is not None and nxt.command != _LAND:
            target_d = self._ned(nxt)[2]
            p = self._pos()
            if p[2] - target_d > P["NAV_MC_ALT_RAD"]:  # below it: climb first, as a takeoff if landed
                self.core.say(6, f"Climb to {self.core.origin[2] - target_d:.1f} meters above home")
                self._climb(target_d)
                return
        self._start_item(seq)

    def deactivate(self) -> None:
        """Leaving Mission mode: the next activation starts its leg from where the vehicle is."""
        self._phase = "idle"
        self._leg = None
        self._yaw_sp = math.nan

    def _climb(self, target_d: float) -> None:
        p = self._pos()
        self._begin_leg((float(p[0]), float(p[1]), float(p[2])), (float(p[0]), float(p[1]), target_d), climb=True)
        self._phase = "climb"
        self._climb_rad = self.core.params["NAV_MC_ALT_RAD"]

    def _start_item(self, seq: int) -> None:
        """Make ``seq`` current and start it; items that need no flight are done at once."""
        items = self.items
        while True:
            if seq >= len(items):
                self._finish()
                return
            self.proto.current_seq = seq
            it = items[seq]
            cmd = it.command
            if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
                if it.param2 > 0:
                    self._speed = float(it.param2)  # at most MPC_XY_VEL_MAX, in _limits
                elif it.param2 == -1:
                    self._speed = math.nan
                self._reached(seq)
                seq += 1
                continue
            if cmd == _RTL:
                self._reached(seq)
                self.proto.current_seq = min(seq + 1, len(items) - 1)
                self.finished = seq + 1 >= len(items)
                self._phase = "idle"
                self.core._set_mode("RTL")
                return
            if cmd == M.MAV_CMD_NAV_DELAY:
                self._phase = "delay"
                self._hold_until_us = self.core.t_us + _us(it.param1)
                return
            if not (it.has_position and cmd in _POSITION_ITEMS):
                self._reached(seq)  # DO_* / camera / DO_JUMP: nothing to fly
                seq += 1
                continue
            break
        self._item_yaw = math.radians(it.param4) if math.isfinite(it.param4) else math.nan
        p = self._pos()
        start = (float(p[0]), float(p[1]), float(p[2]))
        if self._leg is not None and self._phase in ("hold", "fly", "climb"):
            start = self._leg["sp"]  # continue from where the last setpoint ended (the vehicle is there)
        n, e, d = self._ned(it)
        if cmd == _TKO and self.core.landed:
            self._begin_leg(start, (start[0], start[1], d), climb=True)
            self._phase = "climb"
            tko = self.core.origin[2] - d
            rad = self.core.params["NAV_MC_ALT_RAD"]
            self._climb_rad = tko / 2.0 if 0 < tko < rad else rad
            return
        if cmd == _LAND:
            if it.x == 0 and it.y == 0:  # no position: land here
                n, e = start[0], start[1]
            self._land_xy = (n, e)
            self._begin_leg(start, (n, e, start[2]))
            self._phase = "to_land"
            return
        self._begin_leg(start, (n, e, d))
        self._phase = "fly"

    def _begin_leg(self, a, b, climb: bool = False) -> None:
        P = self.core.params
        dx, dy = b[0] - a[0], b[1] - a[1]
        v = self.core.est.velocity
        d = math.dist(a, b)
        u = tuple((bi - ai) / d for ai, bi in zip(a, b)) if d > 1e-9 else (0.0, 0.0, 0.0)
        yaw = math.atan2(dy, dx) if math.hypot(dx, dy) > P["NAV_ACC_RAD"] else math.nan
        self._leg = {"a": a, "b": b, "climb": climb, "bearing": yaw, "sp": b, "near": False,
                     # speed along the leg carried over from the last one (no stop at a fly-through point)
                     "v": max(0.0, float(v[0] * u[0] + v[1] * u[1] + v[2] * u[2]))}
        if not math.isfinite(self._yaw_sp):
            self._yaw_sp = float(self.core.est.euler[2])

    def _limits(self, u, climb: bool) -> tuple[float, float]:
        """Largest speed and acceleration (m/s, m/s^2) along the unit direction ``u`` (NED)."""
        P = self.core.params
        hxy, dz = math.hypot(u[0], u[1]), u[2]
        v_xy = min(self._speed if math.isfinite(self._speed) else P["MPC_XY_CRUISE"], P["MPC_XY_VEL_MAX"])
        v_z = P["MPC_TKO_SPEED"] if climb else (P["MPC_Z_V_AUTO_UP"] if dz < 0 else P["MPC_Z_V_AUTO_DN"])
        a_z = P["MPC_ACC_UP_MAX"] if dz < 0 else P["MPC_ACC_DOWN_MAX"]
        vmax, amax = math.inf, math.inf
        if hxy > 1e-9:
            vmax, amax = v_xy / hxy, P["MPC_ACC_HOR"] / hxy
        if abs(dz) > 1e-9:
            vmax, amax = min(vmax, v_z / abs(dz)), min(amax, a_z / abs(dz))
        return vmax, amax

    def _advance_leg(self, dt: float):
        """Guidance to the leg's end: a velocity setpoint toward it (the speed limits of the direction,
        ramped at the acceleration limit, braking as sqrt(2 a d)), then, once the position loop alone
        asks no more than that speed (MPC_XY_P d), the end as a position setpoint.

        A position setpoint moving along the leg (a carrot) made PX4's position loop overshoot the cruise
        speed by 30 % whenever the vehicle lagged it: PX4 seeds its trajectory from the vehicle's state.
        """
        P = self.core.params
        leg = self._leg
        p = self._pos()
        b = leg["b"]
        dv = (b[0] - p[0], b[1] - p[1], b[2] - p[2])
        d = math.sqrt(dv[0] ** 2 + dv[1] ** 2 + dv[2] ** 2)
        if d < 1e-6 or leg["near"]:
            leg["near"] = True
            return b, (0.0, 0.0, 0.0)
        u = (dv[0] / d, dv[1] / d, dv[2] / d)
        vmax, amax = self._limits(u, leg["climb"])
        v = min(vmax, math.sqrt(2.0 * amax * d), leg["v"] + amax * dt)
        leg["v"] = v
        if min(P["MPC_XY_P"], P["MPC_Z_P"]) * d <= v:
            leg["near"] = True
            return b, (0.0, 0.0, 0.0)
        nan = math.nan
        return (nan, nan, nan), (u[0] * v, u[1] * v, u[2] * v)

    def _yaw(self, dt: float) -> float:
        """Yaw setpoint: the item's yaw, else the leg's bearing (MPC_YAW_MODE 0), slewed at MPC_YAWRAUTO_MAX."""
        want = self._item_yaw
        if not math.isfinite(want) and self._leg is not None and math.isfinite(self._leg["bearing"]):
            want = self._leg["bearing"]
        if not math.isfinite(want):
            return self._yaw_sp
        rate = math.radians(self.core.params["MPC_YAWRAUTO_MAX"])
        err = (want - self._yaw_sp + math.pi) % (2 * math.pi) - math.pi
        self._yaw_sp += max(-rate * dt, min(rate * dt, err))
        return self._yaw_sp

    def step(self, dt: float):
        """One control step in Mission mode (armed): the position controller's trajectory, or None (idle)."""
        core = self.core
        P = core.params
        p = self._pos()
        if self._phase == "idle":
            return None
        if self._phase == "delay":
            if core.t_us >= self._hold_until_us:
                self._reached(self.proto.current_seq)
                self._start_item(self.proto.current_seq + 1)
            sp = self._leg["sp"] if self._leg is not None else tuple(float(c) for c in p)
            return Px4Trajectory(sp, (0.0, 0.0, 0.0), yaw=self._yaw(dt))
        if self._phase == "loiter":
            return Px4Trajectory(self._leg["sp"], (0.0, 0.0, 0.0), yaw=self._yaw(dt))
        if self._phase == "descend":
            h = core.origin[2] - float(p[2])
            alt1, alt2 = P["MPC_LAND_ALT1"], P["MPC_LAND_ALT2"]
            v_fast, v_slow = P["MPC_Z_V_AUTO_DN"], P["MPC_LAND_SPEED"]
            if h >= alt1:
                v = v_fast
            elif h <= alt2 or alt1 <= alt2:
                v = v_slow
            else:
                v = v_slow + (v_fast - v_slow) * (h - alt2) / (alt1 - alt2)
            if core.landed and core.took_off:
                self._reached(self.proto.current_seq)
                self.finished = True
                self._phase = "landed"
                core.say(6, "Mission finished, landed")
            x, y = self._land_xy
            return Px4Trajectory((x, y, math.nan), (math.nan, math.nan, v), yaw=self._yaw(dt))
        if self._phase == "landed":
            return None
        sp, vel = self._advance_leg(dt)
        yaw = self._yaw(dt)
        it = self.items[self.proto.current_seq] if self.proto.current_seq < len(self.items) else None
        done_leg = self._leg["near"]
        if self._phase == "climb":
            if float(p[2]) < self._leg["b"][2] + self._climb_rad:
                if it is not None and it.command == _TKO:
                    self._reached(self.proto.current_seq)
                    self._start_item(self.proto.current_seq + 1)
                else:
                    self._start_item(self.proto.current_seq)
        elif self._phase == "to_land":
            b = self._leg["b"]
            if math.hypot(p[0] - b[0], p[1] - b[1]) <= P["NAV_ACC_RAD"]:
                self._phase = "descend"
        elif self._phase == "fly" and it is not None:
            rad = it.param2 if math.isfinite(it.param2) and it.param2 > 1.1920929e-07 else P["NAV_ACC_RAD"]
            b = self._leg["b"]
            if (done_leg and math.hypot(p[0] - b[0], p[1] - b[1]) <= rad
                    and abs(p[2] - b[2]) <= P["NAV_MC_ALT_RAD"]):
                hold = it.param1 if it.command in (_WP, M.MAV_CMD_NAV_LOITER_TIME) and it.param1 > 0 else 0.0
                if it.command == M.MAV_CMD_NAV_LOITER_UNLIM:
                    self._phase = "loiter"
                else:
                    self._phase = "hold"
                    self._hold_until_us = core.t_us + _us(hold)
        elif self._phase == "hold":
            if core.t_us >= self._hold_until_us:
                self._reached(self.proto.current_seq)
                self._start_item(self.proto.current_seq + 1)
        return Px4Trajectory(sp, vel, yaw=yaw)

    def _finish(self) -> None:
        self.finished = True
        self.proto.current_seq = max(0, len(self.items) - 1)
        self._phase = "loiter"
        if self._leg is None:
            p = self._pos()
            self._begin_leg(tuple(float(c) for c in p), tuple(float(c) for c in p))
        self._leg["a"] = self._leg["b"] = self._leg["sp"] = tuple(float(c) for c in self._pos())
        self._leg["near"] = True
        self.core.say(6, "Mission finished, loitering")

    def _reached(self, seq: int) -> None:
        self.reached.append(seq)
        self._reached_repeats = 10  # PX4 repeats the last MISSION_ITEM_REACHED 10 times at 1 Hz
        self.core._send(self.proto.item_reached(seq))
        self.core._send(self.proto.mission_current())

    def periodic(self):
        """The 1 Hz messages PX4's mission manager sends: MISSION_CURRENT and the last reached item again."""
        out = [self.proto.mission_current()]
        if self.reached and self._reached_repeats > 0 and self.items:
            self._reached_repeats -= 1
            out.append(self.proto.item_reached(self.reached[-1]))
        return out

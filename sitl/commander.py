"""The fake vehicle's commander: flight mode, arming and PX4's supervision of both.

PX4's ``commander`` owns the nav state and the arming state, refuses what PX4 refuses and
watches the flight: the offboard stream's loss (COM_OF_LOSS_T, COM_OBL_RC_ACT), auto-disarm on
the ground (COM_DISARM_PRFLT, COM_DISARM_LAND), TAKEOFF ending in HOLD, RTL ending in LAND.
:class:`Commander` is that state machine over a :class:`~sitl.core.VehicleCore`; what a mode
or an arming change does to the rest of the vehicle (the laws' reset, the log, the mission
mode, the extra HEARTBEAT) it asks the core to do.
"""

from __future__ import annotations

import math

import numpy as np

from . import modes

__all__ = ["Commander", "OBL_ACTION", "MODE_TEXT"]

#: COM_OBL_RC_ACT -> the mode an armed vehicle falls back to when the offboard stream stops.
OBL_ACTION = {0: "POSCTL", 1: "ALTCTL", 2: "POSCTL", 3: "RTL", 4: "LAND", 5: "HOLD"}
#: The mode names of PX4's failsafe STATUSTEXT.
MODE_TEXT = {"POSCTL": "Position", "ALTCTL": "Altitude", "RTL": "Return", "LAND": "Land", "HOLD": "Hold"}


class Commander:
    """Flight mode and arming state of one vehicle (PX4: boot in HOLD, disarmed).

    Parameters
    ----------
    core : VehicleCore
        The vehicle it commands (its time, state, parameters, laws, log and links).
    """

    def __init__(self, core) -> None:
        self.core = core
        self.mode = "HOLD"
        self.armed = False
        self.arm_time_us = 0
        self.took_off = False
        self.landed_since_us: int | None = 0
        self.failsafe = False
        #: An auto mode's position and yaw target (NED m, rad); None: to be taken where the vehicle is.
        self.hold_target: tuple[float, float, float, float] | None = None
        #: Armed on the ground in a hold mode: the motors idle (PX4 does not take off there).
        self.hold_idle = True

    def offboard_live(self) -> bool:
        """True while the last setpoint is younger than COM_OF_LOSS_T."""
        c = self.core
        if c.last_sp_us is None:
            return False
        return c.t_us - c.last_sp_us <= c.params["COM_OF_LOSS_T"] * 1e6

    def supervise(self) -> None:
        """One control step's watch: take-off and landing, offboard loss, auto-disarm, mode ends."""
        c = self.core
        t_us = c.t_us
        P = c.params
        if c.state[2] < c.origin[2] - 0.3:
            if not self.took_off and self.armed:
                self.took_off = True
            self.landed_since_us = None
        elif c.landed:
            if self.landed_since_us is None:
                self.landed_since_us = t_us
        if self.mode == "OFFBOARD" and self.armed and not self.offboard_live():
            action = OBL_ACTION.get(int(P["COM_OBL_RC_ACT"]), "POSCTL")
            self.failsafe = True
            self.set_mode(action)
            c.say(4, f"Offboard signal lost: failsafe {MODE_TEXT.get(action, action)}")
        if self.armed and self.landed_since_us is not None:
            if not self.took_off and t_us - self.arm_time_us >= P["COM_DISARM_PRFLT"] * 1e6 \
                    and P["COM_DISARM_PRFLT"] > 0:
                self.disarm("Disarmed by auto preflight disarming")
            elif self.took_off and t_us - self.landed_since_us >= P["COM_DISARM_LAND"] * 1e6 \
                    and P["COM_DISARM_LAND"] > 0:
                self.disarm("Disarmed by landing")
        if self.mode == "TAKEOFF" and self.hold_target is not None and self.armed:
            if abs(c.state[2] - self.hold_target[2]) < 0.2:
                self.set_mode("HOLD")
        if self.mode == "RTL" and self.hold_target is not None and self.armed:
            if math.hypot(c.state[0] - c.origin[0], c.state[1] - c.origin[1]) < 1.0:
                self.set_mode("LAND")
                # PX4's RTL lands at home, not where the return ended (up to 1 m away)
                self.hold_target = (float(c.origin[0]), float(c.origin[1]), float(c.state[2]),
                                    float(c.state[8]))
                self.hold_idle = False

    def set_hold_here(self) -> None:
        """The auto mode's target from where the vehicle is (TAKEOFF: MIS_TAKEOFF_ALT above home,
        RTL: home at the current altitude, at least 5 m up; the others: here)."""
        c = self.core
        s, origin = c.state, c.origin
        if self.mode == "TAKEOFF":
            z = origin[2] - c.params["MIS_TAKEOFF_ALT"]
            self.hold_target = (float(s[0]), float(s[1]), float(z), float(s[8]))
            self.hold_idle = False
        elif self.mode == "RTL":
            self.hold_target = (float(origin[0]), float(origin[1]), float(min(s[2], origin[2] - 5)),
                                float(s[8]))
            self.hold_idle = c.landed
        else:
            self.hold_target = (float(s[0]), float(s[1]), float(s[2]), float(s[8]))
            self.hold_idle = c.landed

    def set_mode(self, name: str) -> None:
        """Switch to mode ``name`` (no checks: :mod:`sitl.commands` refuses what PX4 refuses)."""
        if name == self.mode:
            return
        c = self.core
        if self.mode == "MISSION":
            c.navigator.deactivate()
        self.mode = name
        self.hold_target = None
        c._pos_state = c._pos_law.initial_state()
        if name != "OFFBOARD":
            c.setpoint = None if self.armed else c.setpoint
        else:
            self.failsafe = False
            if self.armed and c._scenario_t0_us is None:
                c._scenario_t0_us = c.t_us
        if name == "MISSION" and self.armed:
            c.navigator.activate()
        self.state_changed()

    def arm(self) -> None:
        """Arm: the laws start afresh, a new log opens, the scenario's clock starts in OFFBOARD."""
        c = self.core
        self.armed = True
        self.arm_time_us = c.t_us
        self.took_off = False
        self.failsafe = False
        self.landed_since_us = c.t_us if c.landed else None
        self.hold_target = None
        c._reset_laws()
        if self.mode == "OFFBOARD" and c._scenario_t0_us is None:
            c._scenario_t0_us = c.t_us
        c._open_log()
        if self.mode == "MISSION":
            c.navigator.activate()
        self.state_changed()

    def disarm(self, why: str = "") -> None:
        """Disarm (saying ``why`` in a STATUSTEXT when given): motors off, the flight's log closed."""
        c = self.core
        self.armed = False
        c.motors = np.zeros(4)
        c.tau = np.array([1.0, 0.0, 0.0, 0.0])
        if why:
            c.say(6, why)
        self.state_changed()
        c._close_log()

    def status(self) -> tuple[int, bool, int, bool]:
        """``vehicle_status`` as the log records it: nav_state, armed, arm time (us), failsafe."""
        return modes.NAV_STATE_OF.get(self.mode, 0), self.armed, self.arm_time_us, self.failsafe

    def state_changed(self) -> None:
        # An extra HEARTBEAT right away, so that clients see a mode or arming change without
        # waiting up to 1 s for the next periodic one (PX4 only has the periodic one).
        c = self.core
        c._send(c._build("HEARTBEAT", c.t_us))
        c.recorder.status(c.t_us)

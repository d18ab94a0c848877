"""A tiny PX4-like MAVLink vehicle for the node's tests (not the project's fake vehicle).

It speaks just enough of PX4's protocol: HEARTBEAT with PX4 custom modes, COMMAND_ACK for
SET_MESSAGE_INTERVAL / DO_SET_MODE / ARM / NAV_LAND, PARAM_VALUE, ATTITUDE_QUATERNION +
LOCAL_POSITION_NED + EXTENDED_SYS_STATE telemetry, OFFBOARD only after a setpoint stream,
offboard-loss failsafe after COM_OF_LOSS_T. The plant is a point mass whose attitude follows
the setpoint with a first-order lag; thrust = u * full_thrust.
"""

from __future__ import annotations

import asyncio
import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.frames import euler_to_quat, quat_to_euler, rotation_matrix
from px4_smc.link import open_connection
from px4_smc.offboard import px4


class MiniVehicle:
    def __init__(self, *, lockstep=True, rate_hz=100.0, mass=0.8, full_thrust=16.0, hover=0.49,
                 of_loss_t=1.0, tau_att=0.05):
        self.lockstep, self.dt = lockstep, 1.0 / rate_hz
        self.mass, self.full_thrust, self.hover = mass, full_thrust, hover
        self.of_loss_t, self.tau_att = of_loss_t, tau_att
        self.t = 0.0
        self.pos = np.zeros(3)
        self.vel = np.zeros(3)
        self.euler = np.zeros(3)
        self.armed = False
        self.mode = (px4.MAIN_AUTO, px4.SUB_AUTO_LOITER)
        self.sp_att = None  # (euler, thrust)
        self.sp_t = -1e9  # vehicle time of the last setpoint
        self.n_setpoints = 0
        self.telemetry_on = True
        self.events: list[tuple[float, str]] = []
        self.failsafe_at = None
        self._got_sp = asyncio.Event()
        self.conn = None
        self.port = None

    async def start(self):
        self.conn = await open_connection("udpin://127.0.0.1:0", source_system=1, source_component=1)
        self.port = self.conn.local_address[1]
        self.conn.add_listener(self._on_msg)
        self.task = asyncio.create_task(self._run())
        return self

    async def stop(self):
        self.task.cancel()
        try:
            await self.task
        except asyncio.CancelledError:
            pass
        await self.conn.aclose()

    def _on_msg(self, msg):
        t = msg.get_type()
        c = self.conn
        if t == "SET_ATTITUDE_TARGET":
            q = msg.q
            self.sp_att = (quat_to_euler(q), msg.thrust)
            self.sp_t = self.t
            self.n_setpoints += 1
            self._got_sp.set()
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            self.sp_att = ("pos", (msg.x, msg.y, msg.z, msg.yaw))
            self.sp_t = self.t
            self.n_setpoints += 1
            self._got_sp.set()
        elif t == "PARAM_REQUEST_READ":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            vals = {"MPC_THR_HOVER": self.hover, "COM_OF_LOSS_T": self.of_loss_t}
            if name in vals:
                c.send(c.mav.param_value_encode(name.encode(), vals[name], mavlink.MAV_PARAM_TYPE_REAL32, 2, 0))
        elif t == "COMMAND_LONG":
            res = mavlink.MAV_RESULT_ACCEPTED
            if msg.command == mavlink.MAV_CMD_DO_SET_MODE:
                mode = (int(msg.param2), int(msg.param3) if int(msg.param2) == px4.MAIN_AUTO else 0)
                if mode == px4.MODE_OFFBOARD and self.t - self.sp_t > 0.5:
                    res = mavlink.MAV_RESULT_DENIED
                else:
                    self.mode = mode
                    self.events.append((self.t, f"mode {px4.mode_name(px4.custom_mode(*mode))}"))
            elif msg.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                self.armed = msg.param1 > 0.5
                self.events.append((self.t, f"armed {self.armed}"))
            elif msg.command == mavlink.MAV_CMD_NAV_LAND:
                self.mode = px4.MODE_LAND
                self.events.append((self.t, "mode AUTO.LAND"))
            c.send(c.mav.command_ack_encode(msg.command, res, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _heartbeat(self):
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        return self.conn.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base,
                                              px4.custom_mode(*self.mode), mavlink.MAV_STATE_ACTIVE)

    def _plant(self, dt):
        g = 9.81
        if not self.armed:
            self.vel[:] = 0
            return
        if self.mode == px4.MODE_OFFBOARD and self.sp_att is not None and self.sp_att[0] != "pos":
            des, u = self.sp_att
        elif self.mode == px4.MODE_OFFBOARD and self.sp_att is not None:
            x, y, z, yaw = self.sp_att[1]  # crude position controller
            a = 2.0 * (np.array([x, y, z]) - self.pos) - 2.5 * self.vel
            des = (math.atan2(-a[1], g) * 0 + 0.0, 0.0, yaw)
            des = (float(np.clip(a[1] / g, -0.5, 0.5)), float(np.clip(-a[0] / g, -0.5, 0.5)), yaw)
            u = self.hover * (1 - a[2] / g)
        elif self.mode == px4.MODE_LAND:
            des, u = (0.0, 0.0, self.euler[2]), self.hover * (1 + 1.0 * (self.vel[2] - 1.0))
        else:  # HOLD
            des, u = (0.0, 0.0, self.euler[2]), self.hover * (1 + 2.0 * self.vel[2] / g)
        k = dt / self.tau_att
        self.euler += k * (np.array(des) - self.euler)
        R = rotation_matrix(*self.euler)
        f = -R[:, 2] * (float(np.clip(u, 0, 1)) * self.full_thrust) / self.mass + np.array([0, 0, g])
        self.vel += f * dt
        self.pos += self.vel * dt
        if self.pos[2] > 0:
            self.pos[2] = 0.0
            self.vel[2] = min(self.vel[2], 0.0)
            if self.mode == px4.MODE_LAND:
                self.armed = False
                self.events.append((self.t, "landed: disarmed"))

    async def _run(self):
        c = self.conn
        n = 0
        loop = asyncio.get_running_loop()
        while True:
            self._plant(self.dt)
            self.t += self.dt
            n += 1
            if self.armed and self.mode == px4.MODE_OFFBOARD and self.t - self.sp_t > self.of_loss_t:
                self.mode = px4.MODE_HOLD
                self.failsafe_at = loop.time()
                self.events.append((self.t, "offboard lost: HOLD"))
            tb = int(round(self.t * 1000))
            if n % int(round(1 / self.dt)) == 1:
                c.send(self._heartbeat())
                landed = mavlink.MAV_LANDED_STATE_IN_AIR if self.pos[2] < -0.05 else mavlink.MAV_LANDED_STATE_ON_GROUND
                c.send(c.mav.extended_sys_state_encode(0, landed))
            if self.telemetry_on:
                q = euler_to_quat(*self.euler)
                c.send(c.mav.attitude_quaternion_encode(tb, *[float(v) for v in q], 0.0, 0.0, 0.0))
                self._got_sp.clear()
                c.send(c.mav.local_position_ned_encode(tb, *map(float, self.pos), *map(float, self.vel)))
            if self.lockstep and self.telemetry_on and self.mode == px4.MODE_OFFBOARD and self.armed:
                try:
                    await asyncio.wait_for(self._got_sp.wait(), 0.05)
                except TimeoutError:
                    pass
                await asyncio.sleep(0)
            elif self.lockstep:
                await asyncio.sleep(0.0005)
            else:
                await asyncio.sleep(self.dt)

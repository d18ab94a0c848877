"""A new law in one file: the worked example behind ``px4_smc.gains.register_controller``.

A PD position law with feed-forward (desired acceleration -> eq. 13 attitude and
eq. 5 thrust, through the helper the PID baselines share), flown with the paper's
SMC attitude law as its inner loop.
Nothing in px4_smc names it; ``tests/test_new_law.py`` registers it and flies it.
"""

from __future__ import annotations

from dataclasses import dataclass

from px4_smc.control.base import AttitudeTarget, CascadeController
from px4_smc.control.pid import thrust_and_attitude
from px4_smc.control.smc import SmcAttitudeLaw
from px4_smc.gains import gain_path, load_gains
from px4_smc.params import quantity


@dataclass(frozen=True)
class PdGains:
    kp: float = quantity("1/s^2", gt=0.0, default=2.0, doc="position gain")
    kd: float = quantity("1/s", gt=0.0, default=2.8, doc="velocity gain")
    tilt_max_deg: float = quantity("deg", gt=0.0, le=80.0, default=50.0, doc="tilt limit")


@dataclass(frozen=True)
class PdPositionLaw:
    gains: PdGains
    vehicle: object
    gravity: float
    name: str = "pd"

    def initial_state(self):
        return None

    def step(self, state, est, sp, dt):
        g, v = self.gains, self.vehicle
        # desired acceleration, NED (m/s^2): PD on the error plus the reference's own
        a = [sp.acceleration[i] - g.kp * (est.position[i] - sp.position[i])
             - g.kd * (est.velocity[i] - sp.velocity[i]) for i in range(3)]
        phi, theta, psi = (float(c) for c in est.euler)
        # the shared acceleration -> tau_T (eq. 5) and attitude (eq. 13) step the PID baselines use
        tau_t, des_phi, des_theta = thrust_and_attitude(*a, phi, theta, psi, v.mass, v.T_max, self.gravity,
                                                        g.tilt_max_deg)
        return AttitudeTarget(euler=(des_phi, des_theta, sp.yaw), tau_thrust=tau_t), None, {}


def pd_controller(gains: PdGains, vehicle, gravity: float) -> CascadeController:
    inner = SmcAttitudeLaw(load_gains(gain_path("smc", "paper")).gains, vehicle)  # Table 7's attitude SMC
    return CascadeController(PdPositionLaw(gains, vehicle, gravity), inner, name="pd")

"""Vehicle profiles (``configs/vehicles/*.yaml``): what the node believes about the vehicle.

A profile gives the control laws their model (a :class:`~px4_smc.params.VehicleParams`)
and the vehicle's **thrust model**: how a collective force demanded by the
outer loop maps to PX4's normalised thrust ``u`` in [0, 1]:

* ``paper`` — eq. (5): total thrust = 4 T_max u (``u = tau_T - 1`` for the
  profile's own T_max);
* ``hover`` — PX4's linear model around hover: total thrust = m g u / u_hover,
  with ``u_hover`` = MPC_THR_HOVER read from the running PX4 (the profile's
  value when the vehicle does not answer).

Whatever the model gets wrong (mass, thrust scale, thrust curve) is a
constant force error along z that the z observer of eq. (38) absorbs. With the
``hover`` model the law's T_max is the one the model implies, m g / (4 u_hover)
(the YAML's T_max is the airframe's nominal rotor thrust, e.g. SIH_T_MAX).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

from ..config import CONFIG_DIR, ConfigError, build, read_yaml
from ..control.smc import dependent_gains, stability_violations
from ..estimation.consistency import PositionErrorModel
from ..params import VehicleParams, quantity

__all__ = ["VehicleProfile", "PROFILE_DIR", "list_profiles", "load_profile", "force_to_thrust",
           "tau_to_force", "smc_gains_for", "AIRFRAME_PROFILES", "PROFILE_AIRFRAMES", "profile_for_airframe", "thrust_scale"]

PROFILE_DIR = CONFIG_DIR / "vehicles"
#: m/s^2, configs/home.yaml's gravity: a hover profile's T_max is m g / (4 u_hover) with it.
STANDARD_GRAVITY = 9.81


@dataclass(frozen=True)
class VehicleProfile:
    """One vehicle as the offboard node models it."""

    name: str = field(metadata={"unit": "-", "doc": "profile name"})
    vehicle: VehicleParams = field(metadata={"unit": "-", "doc": "model the control laws use"})
    thrust_model: Literal["paper", "hover"] = field(
        default="paper", metadata={"unit": "-", "doc": "paper: F = 4 T_max u; hover: F = m g u / u_hover"})
    hover_thrust: float = quantity("-", gt=0.0, le=0.99, default=0.5,
                                   doc="normalised hover thrust (used by the hover model)")
    hover_param: str = field(default="", metadata={"unit": "-", "doc": "PX4 parameter to read u_hover from"})
    description: str = field(default="", metadata={"unit": "-", "doc": "what it is"})
    velocity_blend_s: float = quantity(
        "s", ge=0.0, le=10.0, default=0.0,
        doc="time constant of the node's velocity blend (NodeConfig.velocity_blend_s); 0: velocity as reported")
    yaw_authority: float = quantity(
        "-", ge=1.0, le=10.0, default=1.0,
        doc="the yaw reference model's yaw torque per unit tau_Y, as a multiple of the vehicle's (its Q_max "
            "scaled): the paper's +-0.1 tau_Y range then spans the yaw acceleration PX4's allocator has at hover; "
            "1: the paper's")
    yaw_rate_lead_s: float = quantity(
        "s", ge=0.0, le=1.0, default=0.0,
        doc="yaw-rate feed-forward sent as the yaw reference's rate plus this times its acceleration: the rate "
            "error PX4's P-only yaw-rate loop needs to give that acceleration, 1 / (MC_YAWRATE_P x yaw "
            "acceleration per unit of PX4's yaw torque); 0: the rate alone")
    ekf_position_error: PositionErrorModel = field(
        default_factory=PositionErrorModel,
        metadata={"unit": "-", "doc": "EKF2's horizontal position error, which the node adds back "
                                      "(NodeConfig.position_correction; gain_s 0: off)"})

    def __post_init__(self):
        if self.thrust_model == "hover" and math.isfinite(self.hover_thrust) and 0.0 < self.hover_thrust < 1.0:
            # the law's T_max is the one the hover model implies: its tau_T = 2 is then exactly u = 1, so it
            # saturates where PX4 does instead of asking 2 % more than there is (SIH: 4 x 5 N against
            # m g / MPC_THR_HOVER = 19.62 N, every full-thrust step of the climb clipped)
            t_max = self.vehicle.mass * STANDARD_GRAVITY / (4.0 * self.hover_thrust)
            if t_max != self.vehicle.T_max:
                object.__setattr__(self, "vehicle", replace(self.vehicle, T_max=t_max))

    def full_thrust(self, gravity: float, hover_thrust: float | None = None) -> float:
        """Total thrust at u = 1 (N) under this profile's thrust model.

        Parameters
        ----------
        gravity : float
            m/s^2.
        hover_thrust : float, optional
            u_hover as read from the vehicle; default the profile's.
        """
        if self.thrust_model == "paper":
            return 4.0 * self.vehicle.T_max
        u_h = self.hover_thrust if hover_thrust is None else hover_thrust
        if not (math.isfinite(u_h) and 0.0 < u_h < 1.0):
            u_h = self.hover_thrust
        return self.vehicle.mass * gravity / u_h

    def with_hover(self, hover_thrust: float) -> VehicleProfile:
        """The same profile with u_hover replaced (a value read from PX4); bad values are ignored."""
        if math.isfinite(hover_thrust) and 0.0 < hover_thrust < 1.0:
            return replace(self, hover_thrust=float(hover_thrust))
        return self


def tau_to_force(tau_thrust: float, vehicle: VehicleParams) -> float:
    """The SMC's thrust control tau_T in [1, 2] -> total thrust (N), eq. (5)."""
    return vehicle.T_max * (4.0 * tau_thrust - 4.0)


def force_to_thrust(force: float, full_thrust: float) -> float:
    """Total thrust demand (N) -> normalised thrust u (unclipped; the supervisor clips).

    Parameters
    ----------
    force : float
        N, along -z body.
    full_thrust : float
        N at u = 1 (:meth:`VehicleProfile.full_thrust`).
    """
    return force / full_thrust


def thrust_scale(profile: VehicleProfile, gravity: float, hover_thrust: float | None = None) -> float:
    """The node's thrust model as one factor: normalised thrust u = scale * (tau_T - 1) (before the clip).

    :func:`tau_to_force` then :func:`force_to_thrust` with the profile's
    :meth:`~VehicleProfile.full_thrust` (``hover_thrust``: u_hover as read from the vehicle) is
    linear in tau_T - 1; this is its slope, what the in-process loops use to fly as the node does.
    """
    return force_to_thrust(tau_to_force(2.0, profile.vehicle), profile.full_thrust(gravity, hover_thrust))


def smc_gains_for(gains, vehicle: VehicleParams):
    """SMC gains with k2, k4, k6, k8 re-derived from a1..a4 for ``vehicle`` (section 2.2 equalities).

    Table 7 was tuned for the Table 5 vehicle; for another vehicle the same
    surface slopes a1..a4 keep the Lyapunov conditions only with the dependent
    gains recomputed. For Table 5 this returns the file's gains unchanged.
    """
    if not stability_violations(gains, vehicle):
        return gains
    return replace(gains, **dependent_gains(gains.a1, gains.a2, gains.a3, gains.a4, vehicle))


def list_profiles() -> list[str]:
    """Names of the shipped profiles."""
    return sorted(p.stem for p in PROFILE_DIR.glob("*.yaml"))


def load_profile(name_or_path: str | os.PathLike[str]) -> VehicleProfile:
    """Load a profile by name (``configs/vehicles/<name>.yaml``) or path.

    Raises
    ------
    ConfigError
        Unknown profile, or a key that does not validate (names file and key).
    """
    p = Path(name_or_path)
    if not p.suffix:
        p = PROFILE_DIR / f"{name_or_path}.yaml"
    if not p.exists():
        raise ConfigError(str(p), "", "a vehicle profile (one of: " + ", ".join(list_profiles()) + ")",
                          "no such file")
    return build(VehicleProfile, read_yaml(p), str(p))


#: The node's profile for each shipped PX4 airframe (``fly --airframe NAME`` without ``--vehicle``).
AIRFRAME_PROFILES = {"jmavsim_iris": "jmavsim_iris", "sih_quadx": "px4_sih_quadx"}
#: The PX4 airframe of each shipped PX4 profile (its gains: configs/gains/smc_px4_<airframe>.yaml).
PROFILE_AIRFRAMES = {v: k for k, v in AIRFRAME_PROFILES.items()}


def profile_for_airframe(airframe) -> VehicleProfile:
    """The vehicle profile the node flies a PX4 airframe with.

    A shipped airframe (by its ``name``) gets its shipped profile (:data:`AIRFRAME_PROFILES`);
    any other airframe file a ``hover`` profile of its own vehicle, with the hover thrust read from
    ``MPC_THR_HOVER`` (the airframe's logged value when the vehicle does not answer).

    Parameters
    ----------
    airframe : px4_smc.model.px4_airframe.Px4Airframe
    """
    name = AIRFRAME_PROFILES.get(airframe.name)
    if name is not None:
        return load_profile(name)
    hover = float(airframe.px4.get("MPC_THR_HOVER", 0.5))
    return VehicleProfile(name=airframe.name, vehicle=airframe.vehicle, thrust_model="hover",
                          hover_thrust=hover if 0.0 < hover <= 0.99 else 0.5, hover_param="MPC_THR_HOVER",
                          description=f"PX4 airframe {airframe.name} (its own vehicle, hover thrust model)")

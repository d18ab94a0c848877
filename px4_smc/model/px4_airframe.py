"""A PX4 airframe as data: PX4's inner-loop parameters, its control allocation, the simulator's vehicle.

``configs/px4_airframes/NAME.yaml`` (written by ``scripts/px4_airframe_from_ulog.py`` from a PX4
SITL log, so every PX4 number is the one PX4 flew with) holds

* ``px4``: the PX4 parameters the inner loop acts on, as logged (``MC_*``, ``MPC_THR_HOVER``,
  ``THR_MDL_FAC``, ``IMU_*GYRO*``, ``CA_*`` rotor geometry, ...);
* ``vehicle``: the physical model the SITL simulator flies (SIH: its ``SIH_*`` parameters;
  jMAVSim: its built-in quadrotor), in the plant's terms (Table 5's fields);
* ``motor``: the rotor time constant (s) and the linear drag SIH applies (``SIH_KDV``, ``SIH_KDW``);
* ``identified``: quantities measured on the log (the allocation check, the yaw-torque filter,
  the setpoint-to-response delay), for the record;
* ``sensors`` (optional): the simulator's sensors and what PX4's EKF2 assumes of them, a file of
  ``configs/px4_sensors/`` (:func:`load_px4_sensors`; SIH: ``sih``). The fake vehicle and
  ``simulate --airframe`` then sample those sensors, and the EKF (``--estimator ekf``) takes the
  file's estimator figures; with the truth estimator the sensors feed telemetry only.

:func:`allocation_matrix` is PX4's control allocation for a multirotor
(``ActuatorEffectivenessRotors`` + ``ControlAllocationPseudoInverse``): the rotor
effectiveness, its pseudo-inverse, roll and pitch normalised together, yaw and thrust
each on their own. On both SITL logs it reproduces the logged ``actuator_motors`` from
``vehicle_torque_setpoint`` and ``vehicle_thrust_setpoint`` to three decimals.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..config import CONFIG_DIR, ConfigError, build, read_yaml
from ..params import EstimatorParams, SensorParams, VehicleParams

__all__ = ["AIRFRAME_DIR", "AIRFRAMES", "SENSORS_DIR", "Px4Airframe", "CommandDelay", "allocation_matrix",
           "load_airframe", "airframe_path", "load_px4_sensors", "KERNELS"]

#: Where the shipped airframe files live.
AIRFRAME_DIR = CONFIG_DIR / "px4_airframes"
#: The shipped airframes (``--airframe`` choices).
AIRFRAMES = ("jmavsim_iris", "sih_quadx")
#: Where the shipped sensor files of PX4 simulators live (an airframe's ``sensors`` key names one).
SENSORS_DIR = CONFIG_DIR / "px4_sensors"


def allocation_matrix(px4: Mapping[str, float]) -> np.ndarray:
    """PX4's normalised multirotor allocation from the ``CA_ROTOR*`` parameters.

    Returns
    -------
    numpy.ndarray, shape (n, 4)
        Row i: motor i's command per unit of (roll torque, pitch torque, yaw torque,
        collective thrust), PX4's normalised units; motors = A @ (u_r, u_p, u_y, T).
    """
    n = int(px4["CA_ROTOR_COUNT"])
    if n < 1:
        raise ValueError("CA_ROTOR_COUNT: expected at least 1 rotor")
    B = np.zeros((6, n))
    for i in range(n):
        pos = np.array([float(px4[f"CA_ROTOR{i}_P{c}"]) for c in "XYZ"])
        axis = np.array([float(px4[f"CA_ROTOR{i}_A{c}"]) for c in "XYZ"])
        norm = np.linalg.norm(axis)
        if not norm > 0:
            raise ValueError(f"CA_ROTOR{i}_AX..AZ: expected a non-zero rotor axis")
        axis = axis / norm
        ct, km = float(px4[f"CA_ROTOR{i}_CT"]), float(px4[f"CA_ROTOR{i}_KM"])
        B[0:3, i] = ct * np.cross(pos, axis) - ct * km * axis  # moment
        B[3:6, i] = ct * axis  # thrust
    mix = np.linalg.pinv(B)
    # ControlAllocationPseudoInverse: one scale for roll and pitch, yaw and thrust their own
    s_rp = math.sqrt(max(float(mix[:, 0] @ mix[:, 0]), float(mix[:, 1] @ mix[:, 1])) / (n / 2.0))
    s_y = float(mix[:, 2].max())
    s_t = float(np.mean([np.linalg.norm(mix[i, 3:6]) for i in range(n)]))
    for j, sc in ((0, s_rp), (1, s_rp), (2, s_y), (3, s_t), (4, s_t), (5, s_t)):
        if sc > 1e-9:
            mix[:, j] /= sc
    mix[np.abs(mix) < 1e-3] = 0.0
    # collective thrust T >= 0 is thrust_body z = -T
    return np.column_stack([mix[:, 0], mix[:, 1], mix[:, 2], -mix[:, 5]])


def _allocate_kernel(A, P, u0, u1, u2, thrust, fac, out):
    """PX4's allocation in scalar form: ``out`` <- motor commands in [0, 1]; returns the saturation.

    ``A`` (n, 4) is :func:`allocation_matrix`, ``P`` (4, n) its pseudo-inverse, ``fac`` THR_MDL_FAC.
    The saturation per torque axis (+1 / -1: not achieved upwards / downwards, 0: achieved) is
    what PX4's control_allocator_status gives the rate controller. :meth:`Px4Airframe.allocate`,
    the in-process loop and the compiled rollout all run this function.
    """
    n = A.shape[0]
    clipped = False
    for i in range(n):
        m = A[i, 0] * u0 + A[i, 1] * u1 + A[i, 2] * u2 + A[i, 3] * thrust
        c = 0.0 if m < 0.0 else (1.0 if m > 1.0 else m)
        if c != m:
            clipped = True
        out[i] = c
    s0 = s1 = s2 = 0.0
    if clipped:
        a0 = a1 = a2 = 0.0
        for i in range(n):
            a0 += P[0, i] * out[i]
            a1 += P[1, i] * out[i]
            a2 += P[2, i] * out[i]
        d0, d1, d2 = u0 - a0, u1 - a1, u2 - a2
        s0 = 1.0 if d0 > 1e-6 else (-1.0 if d0 < -1e-6 else 0.0)
        s1 = 1.0 if d1 > 1e-6 else (-1.0 if d1 < -1e-6 else 0.0)
        s2 = 1.0 if d2 > 1e-6 else (-1.0 if d2 < -1e-6 else 0.0)
    if fac > 0.0:  # PX4's thrust model: command = f^-1(thrust), f(x) = (1 - fac) x + fac x^2
        for i in range(n):
            m = (-(1.0 - fac) + math.sqrt((1.0 - fac) ** 2 + 4.0 * fac * out[i])) / (2.0 * fac)
            out[i] = 0.0 if m < 0.0 else (1.0 if m > 1.0 else m)
    return (s0, s1, s2)


def _drag_kernel(kdv, kdw, mass, jx, jy, jz, vx, vy, vz, wn, we, wd, p, q, r):
    """Linear drag (SIH's): (acceleration N, E, D in m/s^2, angular acceleration p, q, r in rad/s^2)."""
    c = -kdv / mass
    return (c * (vx - wn), c * (vy - we), c * (vz - wd), -kdw * p / jx, -kdw * q / jy, -kdw * r / jz)


#: The scalar functions of this module, for a caller that compiles them (the compiled rollout).
KERNELS = (_allocate_kernel, _drag_kernel)


@dataclass(frozen=True)
class Px4Airframe:
    """One PX4 SITL airframe (see the module docstring).

    Attributes
    ----------
    name, description : str
    px4 : Mapping[str, float]
        PX4 parameters as logged.
    vehicle : VehicleParams
        The simulator's vehicle in the plant's terms (eq. 1, 3).
    motor_time_constant : float
        First-order rotor lag (s); 0 = none.
    command_delay : float
        Latency of PX4's inner loop on this simulator that the fake vehicle's PX4 emulation does not
        otherwise have (s), lumped between the allocator and the rotors: the motor commands of a control
        step reach the rotors :meth:`command_delay_steps` control steps later (:class:`CommandDelay`).
        0 = none.
    linear_drag, linear_rot_drag : float
        Linear drag, N/(m/s) and N m/(rad/s) (SIH's model); 0 for jMAVSim (its drag is quadratic:
        ``vehicle.K1``).
    identified : Mapping
        Measured on the log (for the record; the simulation does not read it).
    source : Mapping
        Where the numbers came from (log, PX4 version, airframe id).
    int_params : frozenset of str
        The ``px4`` names written as integers in the file (PX4's INT32 parameters: ``SYS_AUTOSTART``,
        ``CA_ROTOR_COUNT``, ...), so that a fake vehicle reports them with PX4's type.
    sensors : SensorParams or None
        The simulator's sensors (the ``sensors`` file's ``sensors``); None: the configuration's.
    estimator_overrides : Mapping
        :class:`~px4_smc.estimation.params.EstimatorParams` fields the EKF takes over
        ``EstimatorParams.from_sensors`` (the file's ``estimator``: what EKF2 assumes).
    """

    name: str
    description: str
    px4: Mapping[str, float]
    vehicle: VehicleParams
    motor_time_constant: float = 0.0
    command_delay: float = 0.0
    linear_drag: float = 0.0
    linear_rot_drag: float = 0.0
    identified: Mapping[str, Any] = field(default_factory=dict)
    source: Mapping[str, Any] = field(default_factory=dict)
    int_params: frozenset = frozenset()
    sensors: SensorParams | None = None
    estimator_overrides: Mapping[str, Any] = field(default_factory=dict)

    def configure(self, cfg):
        """``cfg`` with this airframe's vehicle, and its simulator's sensors when it names them."""
        from dataclasses import replace

        cfg = replace(cfg, vehicle=self.vehicle)
        return cfg if self.sensors is None else replace(cfg, sensors=self.sensors)

    @property
    def allocation(self) -> np.ndarray:
        """:func:`allocation_matrix` of ``px4`` (computed once)."""
        a = self.__dict__.get("_allocation")
        if a is None:
            a = allocation_matrix(self.px4)
            object.__setattr__(self, "_allocation", a)
        return a

    def motors(self, u_roll: float, u_pitch: float, u_yaw: float, thrust: float) -> np.ndarray:
        """PX4's allocation of normalised torques and collective thrust -> motor commands in [0, 1].

        Saturation is a clip per motor (PX4's sequential desaturation, CA_METHOD 2, which gives
        up yaw first, is not modelled: on a symmetric quad at hover thrust, a yaw demand beyond
        the motors' range gives the same motors either way).
        """
        return self.allocate(u_roll, u_pitch, u_yaw, thrust)[0]

    def allocate(self, u_roll: float, u_pitch: float, u_yaw: float,
                 thrust: float) -> tuple[np.ndarray, tuple[float, float, float]]:
        """:meth:`motors` and the saturation per torque axis (+1 / -1: torque not achieved upwards /
        downwards), what PX4's control_allocator_status reports to the rate controller."""
        out = np.empty(self.allocation.shape[0])
        sat = _allocate_kernel(self.allocation, self.allocation_pinv, float(u_roll), float(u_pitch), float(u_yaw),
                               float(thrust), float(self.px4.get("THR_MDL_FAC", 0.0)), out)
        return out, sat

    @property
    def allocation_pinv(self) -> np.ndarray:
        """The pseudo-inverse of :attr:`allocation` (computed once): achieved torques from motors."""
        p = self.__dict__.get("_alloc_pinv")
        if p is None:
            p = np.linalg.pinv(self.allocation)
            object.__setattr__(self, "_alloc_pinv", p)
        return p

    def motor_alpha(self, dt: float) -> float:
        """The exact first-order lag step over ``dt`` (s): ``m += alpha (cmd - m)``."""
        tau = self.motor_time_constant
        return 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt / tau)

    def command_delay_steps(self, dt: float) -> int:
        """:attr:`command_delay` in control steps of ``dt`` (s), to the nearest step."""
        return int(round(self.command_delay / dt)) if self.command_delay > 0.0 else 0

    def drag(self, state: np.ndarray, wind) -> tuple[np.ndarray, np.ndarray]:
        """Linear drag as (acceleration NED m/s^2, angular acceleration body rad/s^2)."""
        v = self.vehicle
        st = [float(x) for x in state]
        d = _drag_kernel(self.linear_drag, self.linear_rot_drag, v.mass, v.Jx, v.Jy, v.Jz, st[3], st[4], st[5],
                         float(wind[0]), float(wind[1]), float(wind[2]), st[9], st[10], st[11])
        return np.array(d[0:3]), np.array(d[3:6])


class CommandDelay:
    """Motor commands held back ``steps`` control steps (:attr:`Px4Airframe.command_delay`).

    Call it once a control step with the allocator's commands: it returns those of ``steps`` calls
    before (the first call's until there are that many). ``steps`` 0 passes them through.
    """

    def __init__(self, steps: int):
        self.steps = int(steps)
        self._queue: deque[np.ndarray] = deque()

    def __call__(self, cmd: np.ndarray) -> np.ndarray:
        if self.steps <= 0:
            return cmd
        if not self._queue:
            self._queue.extend(np.array(cmd, dtype=float) for _ in range(self.steps))
        self._queue.append(np.array(cmd, dtype=float))
        return self._queue.popleft()

    def reset(self) -> None:
        """Forget the held commands (a restart: the next call starts the queue anew)."""
        self._queue.clear()


def airframe_path(name: str | Path) -> Path:
    """A shipped airframe's file (``jmavsim_iris``) or a path as given."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return AIRFRAME_DIR / f"{name}.yaml"


def load_px4_sensors(name: str | Path) -> tuple[SensorParams, dict]:
    """A PX4 simulator's sensor file: ``(SensorParams, EstimatorParams overrides)``.

    Parameters
    ----------
    name : str or Path
        A shipped name (``configs/px4_sensors/NAME.yaml``, e.g. ``sih``) or a YAML path. The file
        holds ``sensors`` (every :class:`~px4_smc.params.SensorParams` field the simulator sets;
        the rest keep their defaults) and optionally ``estimator`` (fields of
        :class:`~px4_smc.estimation.params.EstimatorParams`).

    Returns
    -------
    tuple
        The sensors, and the estimator fields given (validated), as a dict.
    """
    p = Path(name)
    path = p if p.suffix in (".yaml", ".yml") else SENSORS_DIR / f"{name}.yaml"
    file = str(path)
    if not path.exists():
        shipped = ", ".join(sorted(q.stem for q in SENSORS_DIR.glob("*.yaml")))
        raise ConfigError(file, "", f"a sensors file (shipped: {shipped})", str(name))
    data = read_yaml(path)
    if not isinstance(data, dict) or "sensors" not in data:
        raise ConfigError(file, "sensors", "this key (a mapping of sensor figures)")
    for k in data:
        if k not in ("sensors", "estimator"):
            raise ConfigError(file, str(k), "a known key (one of: sensors, estimator)", "unknown key")
    sensors = build(SensorParams, data["sensors"], file, "sensors")
    est = data.get("estimator") or {}
    built = build(EstimatorParams, est, file, "estimator")
    return sensors, {k: getattr(built, k) for k in est}


def load_airframe(name: str | Path) -> Px4Airframe:
    """Read an airframe file; any problem is a one-line :class:`~px4_smc.config.ConfigError`."""
    path = airframe_path(name)
    file = str(path)
    if not path.exists():
        raise ConfigError(file, "", f"an airframe file (shipped: {', '.join(AIRFRAMES)})", str(name))
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(file, "", "a mapping")
    for key in ("name", "px4", "vehicle"):
        if key not in data:
            raise ConfigError(file, key, "this key")
    px4 = data["px4"]
    if not isinstance(px4, dict) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                            and math.isfinite(v) for v in px4.values()):
        raise ConfigError(file, "px4", "a mapping of PX4 parameter names to finite numbers")
    vehicle = build(VehicleParams, data["vehicle"], file, "vehicle")
    motor = data.get("motor", {}) or {}
    if not isinstance(motor, dict):
        raise ConfigError(file, "motor", "a mapping")
    vals = {}
    for key, lo in (("time_constant", 0.0), ("command_delay", 0.0), ("linear_drag", 0.0), ("linear_rot_drag", 0.0)):
        v = motor.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= lo):
            raise ConfigError(file, f"motor.{key}", "a finite number >= 0", v)
        vals[key] = float(v)
    sensors, est = None, {}
    if data.get("sensors") is not None:
        if not isinstance(data["sensors"], str):
            raise ConfigError(file, "sensors", "a sensors file name (configs/px4_sensors/) or path", data["sensors"])
        sp = data["sensors"]
        if sp.endswith((".yaml", ".yml")) and not Path(sp).is_absolute():
            sp = str(path.parent / sp)  # a path is relative to the airframe file
        sensors, est = load_px4_sensors(sp)
    af = Px4Airframe(name=str(data["name"]), description=str(data.get("description", "")),
                     px4={str(k): float(v) for k, v in px4.items()}, vehicle=vehicle,
                     motor_time_constant=vals["time_constant"], command_delay=vals["command_delay"],
                     linear_drag=vals["linear_drag"],
                     linear_rot_drag=vals["linear_rot_drag"], identified=data.get("identified") or {},
                     source=data.get("source") or {},
                     int_params=frozenset(str(k) for k, v in px4.items() if isinstance(v, int)),
                     sensors=sensors, estimator_overrides=est)
    try:
        af.allocation
    except KeyError as exc:
        raise ConfigError(file, f"px4.{exc.args[0]}", "this PX4 parameter (rotor geometry)") from None
    except ValueError as exc:
        raise ConfigError(file, "px4", str(exc)) from None
    return af

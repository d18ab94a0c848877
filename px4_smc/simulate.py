"""The closed loop in-process: plant + (sensors + estimator) + controller, seeded.

This is the one simulation loop of the project (the paper's Simulink stage
with ``estimator: truth``, its PX4 stage with ``estimator: ekf``). The plant
runs at ``simulation.physics_rate`` (RK4, 1 kHz), the controller at
``simulation.control_rate`` with a zero-order hold on its motor commands.

With ``airframe`` (a :class:`~px4_smc.model.px4_airframe.Px4Airframe`) the same loop flies
a PX4 SITL airframe as the fake vehicle does (``sitl.VehicleCore(airframe=...)``): the
airframe's vehicle as the plant, PX4's normalised torques (the inner law's ``u_roll``,
``u_pitch``, ``u_yaw``) and the thrust through PX4's allocation for its rotors
(:meth:`~px4_smc.model.px4_airframe.Px4Airframe.allocate`, its saturation fed back to the rate
integrators), the rotor lag and the airframe's linear drag, both held over the control period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .estimate import StateEstimate, estimate_from_state
from .model.dynamics import DIVERGENCE_LIMIT, initial_state
from .model.mixer import motors_from_virtual
from .model.px4_airframe import CommandDelay
from .params import Config
from .scenarios import Scenario, reference
from .sim.env import environment_table
from .sim.loop import run
from .sim.step import Plant
from .sim.timing import Timing

__all__ = ["SimResult", "simulate", "DIVERGENCE_LIMIT"]


@dataclass
class SimResult:
    """Time series of one flight, sampled at every control step.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Time (s).
    state : numpy.ndarray, shape (N, 12)
        True state (see :mod:`px4_smc.model.dynamics`).
    estimate : numpy.ndarray, shape (N, 12)
        What the controller saw, same layout.
    setpoint : numpy.ndarray, shape (N, 4)
        des_x, des_y, des_z (m, NED), des_psi (rad).
    tau : numpy.ndarray, shape (N, 4)
        [tau_T, tau_P, tau_R, tau_Y] applied.
    target : numpy.ndarray, shape (N, 3)
        The outer loop's des_phi, des_theta, des_psi (rad).
    outputs : dict of numpy.ndarray
        The controller's logged signals (surfaces, observer estimates).
    force_dist, torque_dist, wind : numpy.ndarray, shape (N, 3)
        The true disturbances (m/s^2 NED, rad/s^2 body) and wind (m/s NED).
    diverged : bool
        True when the flight was stopped early (non-finite or far away).
    """

    scenario: str
    controller: str
    seed: int
    estimator: str
    t: np.ndarray
    state: np.ndarray
    estimate: np.ndarray
    setpoint: np.ndarray
    tau: np.ndarray
    target: np.ndarray
    outputs: dict[str, np.ndarray]
    force_dist: np.ndarray
    torque_dist: np.ndarray
    wind: np.ndarray
    diverged: bool = False
    extras: dict[str, Any] = field(default_factory=dict)


def _estimate_row(est: StateEstimate) -> np.ndarray:
    return np.concatenate([est.position, est.velocity, est.euler, est.rates])


def simulate(
    scenario: Scenario,
    controller: Any,
    cfg: Config,
    *,
    estimator: str | None = None,
    seed: int | None = None,
    duration: float | None = None,
    estimation_factory: Callable[..., Any] | None = None,
    compiled_plant: bool | None = None,
    airframe: Any = None,
    thrust_scale: float = 1.0,
) -> SimResult:
    """Fly one scenario in-process.

    Parameters
    ----------
    scenario : Scenario
        References, wind and disturbances.
    controller : object
        Anything with ``initial_state()`` and ``step(state, est, sp, dt) ->
        (Command, state)`` (see :mod:`px4_smc.control.base`).
    cfg : Config
        Tables 1-5 and the simulation section.
    estimator : {"truth", "ekf"}, optional
        Overrides ``cfg.simulation.estimator``.
    seed : int, optional
        Overrides ``cfg.simulation.seed`` (sensor noise, gusts).
    duration : float, optional
        Overrides the scenario's duration (s).
    compiled_plant : bool, optional
        Step the plant with the numba-compiled :func:`px4_smc.sim.step.plant_step`
        (the very kernels :func:`~px4_smc.model.dynamics.rk4_step` runs, bit for bit the
        same numbers, about a quarter of the loop's time saved). None (default): when numba
        is available (:func:`px4_smc.sim.kernels.available`); False: plain Python,
        the readable reference the fast-rollout tests compare with (:class:`px4_smc.sim.step.Plant`).
    airframe : Px4Airframe, optional
        Fly this PX4 airframe (see the module docstring); ``controller`` must be a cascade whose
        inner law is PX4's (:class:`~px4_smc.control.px4_attitude.Px4AttitudeLaw`, e.g. with
        ``control.px4_attitude.airframe_attitude_params(airframe)``): its ``u_*`` outputs are allocated.
    thrust_scale : float
        With ``airframe``: PX4's normalised thrust = ``thrust_scale * (tau_T - 1)``, clipped to
        [0, 1], ``tau_T`` the outer law's (the offboard node's thrust model,
        :func:`px4_smc.offboard.profile.thrust_scale`; 1 = eq. 5 on the plant's own T_max).

    Returns
    -------
    SimResult
    """
    sim = cfg.simulation
    estimator = estimator or sim.estimator
    seed = sim.seed if seed is None else seed
    duration = scenario.duration if duration is None else duration
    timing = Timing.from_config(sim, duration)
    n_ctrl, dt_ctrl = timing.n_ctrl, timing.dt_ctrl

    vehicle, g = (cfg.plant if airframe is None else airframe.vehicle), cfg.home.gravity  # what flies, not the law's model
    if airframe is not None:
        # the estimator's model is the airframe's too, and its sensors are the simulator's when it names them
        cfg = airframe.configure(cfg)
        alpha = airframe.motor_alpha(dt_ctrl)
        delay = CommandDelay(airframe.command_delay_steps(dt_ctrl))
        has_drag = bool(airframe.linear_drag or airframe.linear_rot_drag)
    home = (cfg.home.init_north, cfg.home.init_east, cfg.home.init_down)
    state = initial_state(tuple(a + b for a, b in zip(home, scenario.start)))

    chain = None
    if estimator == "ekf":
        if estimation_factory is None:
            from .estimation import make_estimation_chain as estimation_factory  # noqa: N813
        overrides = airframe.estimator_overrides if airframe is not None else {}
        chain = estimation_factory(cfg, seed=seed, initial_state=state, **overrides)
    elif estimator != "truth":
        raise ValueError(f"estimator: expected truth or ekf, got {estimator!r}")

    T = np.empty(n_ctrl)
    S = np.empty((n_ctrl, 12))
    E = np.empty((n_ctrl, 12))
    SP = np.empty((n_ctrl, 4))
    TAU = np.empty((n_ctrl, 4))
    TGT = np.empty((n_ctrl, 3))
    FD = np.empty((n_ctrl, 3))
    TD = np.empty((n_ctrl, 3))
    W = np.empty((n_ctrl, 3))
    outputs: dict[str, np.ndarray] = {}

    # the environment at every physics step (the gusts drawn from the seed), as the rollouts fly it
    env_tab = environment_table(scenario, cfg.wind, timing.n_phys, timing.dt, np.random.default_rng(seed))
    cstate = controller.initial_state()
    motors = np.zeros(4)

    def control(j: int, t: float, state: np.ndarray, env: np.ndarray):
        nonlocal cstate, motors
        est = estimate_from_state(t, state) if chain is None else chain.estimate(t)
        sp = reference(scenario, t)
        cmd, cstate = controller.step(cstate, est, sp, dt_ctrl)
        wind = env[0:3]
        held = None
        if airframe is None:
            motors = motors_from_virtual(cmd.tau, vehicle)
        else:
            motors, cstate = _airframe_motors(airframe, cmd, cstate, motors, alpha, thrust_scale, delay)
            if has_drag:  # held over the control period, as the fake vehicle holds it
                held = airframe.drag(state, wind)
        T[j] = t
        S[j] = state
        E[j] = _estimate_row(est)
        SP[j] = (*sp.position, sp.yaw)
        TAU[j] = cmd.tau
        TGT[j] = cmd.target.euler
        W[j], FD[j], TD[j] = wind, env[3:6], env[6:9]
        for name, val in cmd.outputs.items():
            arr = outputs.get(name)
            if arr is None:
                arr = outputs[name] = np.full(n_ctrl, np.nan)
            arr[j] = val
        return motors, held

    # the accelerometer reads what accelerates the vehicle, the airframe's drag included
    # (as the fake vehicle, which folds the drag into its force disturbance)
    j, diverged = run(timing, state, Plant(vehicle, g, compiled_plant), env_tab, control,
                      None if chain is None else chain.step)

    def cut(a: np.ndarray) -> np.ndarray:
        return a[:j]

    name = getattr(controller, "name", type(controller).__name__)
    return SimResult(
        scenario=scenario.name, controller=name, seed=seed, estimator=estimator,
        t=cut(T), state=cut(S), estimate=cut(E), setpoint=cut(SP), tau=cut(TAU), target=cut(TGT),
        outputs={k: cut(v) for k, v in outputs.items()},
        force_dist=cut(FD), torque_dist=cut(TD), wind=cut(W), diverged=diverged,
    )


def _airframe_motors(airframe: Any, cmd: Any, cstate: Any, motors: np.ndarray, alpha: float,
                     thrust_scale: float, delay: Any) -> tuple[np.ndarray, Any]:
    """PX4's allocation of the inner law's torques and the thrust, the saturation fed back, the airframe's
    command delay, the rotor lag."""
    out = cmd.outputs
    try:
        u = (out["u_roll"], out["u_pitch"], out["u_yaw"])
    except KeyError:
        raise ValueError("airframe: the inner law must be PX4's (Px4AttitudeLaw: u_roll, u_pitch, u_yaw)") from None
    thrust = min(1.0, max(0.0, thrust_scale * (float(cmd.target.tau_thrust) - 1.0)))
    m_cmd, sat = airframe.allocate(float(u[0]), float(u[1]), float(u[2]), thrust)
    inner = getattr(cstate, "inner", None)
    if inner is not None and hasattr(inner, "saturation") and inner.saturation != sat:
        from dataclasses import replace as _replace

        cstate = _replace(cstate, inner=_replace(inner, saturation=sat))
    return motors + alpha * (delay(m_cmd) - motors), cstate


def finite_or(x: float, default: float) -> float:
    """``x`` if finite else ``default``."""
    return x if math.isfinite(x) else default

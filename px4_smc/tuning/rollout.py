"""The fast rollout: one closed-loop flight (plant at 1 kHz + controller + six DOB), compiled.

Nothing here re-states a law or the plant. The loop below calls the scalar
kernels that the readable API itself runs (:func:`px4_smc.model.dynamics._rk4_kernel`,
:func:`px4_smc.model.mixer._mixer_kernel`, :func:`px4_smc.model.ground.apply_ground`,
:func:`px4_smc.control.smc._smc_kernel`, the PID baselines'
:func:`px4_smc.control.pid._pid_position_controller_kernel` and
:func:`~px4_smc.control.pid._pid_rate_controller_kernel`, and what they call); with numba
installed those very function objects are registered as jit-able and the loop
is compiled with ``numba.njit``; without numba the same loop runs as plain
Python (slow, but the same numbers). ``tests/test_fast_rollout.py`` holds the
loop to :func:`px4_smc.simulate.simulate`.

Differences from :func:`~px4_smc.simulate.simulate`, on purpose:

* the controller sees the true state, optionally plus seeded white noise
  (:class:`NoiseSpec`) instead of the sensor chain + EKF;
* references, wind and force / torque disturbances are tabulated once per
  scenario (they are the same for every particle); stochastic gusts are not
  supported (a :class:`ValueError` says so);
* only the state and the applied virtual controls are recorded.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..control import base as _base
from ..control import observer as _observer
from ..control import pid as _pid
from ..control import smc as _smc
from ..frames import wrap_pi
from ..model import dynamics as _dyn
from ..model import ground as _ground
from ..model import mixer as _mixer
from ..model.wind import WindModel
from ..params import Config
from ..scenarios import Scenario, reference

__all__ = [
    "NoiseSpec",
    "PreparedFlight",
    "FastResult",
    "prepare_flight",
    "fly",
    "controller_kernel",
    "pack_gains",
    "numba_available",
    "CONTROLLER_KERNELS",
]

try:  # numba is optional: PX4_SMC_NO_NUMBA=1 forces the plain-Python path
    if os.environ.get("PX4_SMC_NO_NUMBA"):
        raise ImportError
    import numba as _numba
    from numba.extending import register_jitable as _register_jitable
except ImportError:  # pragma: no cover - exercised when numba is absent
    _numba = None


def numba_available() -> bool:
    """True when the loop is compiled (numba importable and not disabled)."""
    return _numba is not None


#: Every scalar function the loop reaches, in the modules that own them.
_SHARED_KERNELS: tuple[Callable[..., Any], ...] = (
    _base.sat,
    wrap_pi,
    _observer.dob_step,
    _mixer._forces_kernel,
    _mixer._mixer_kernel,
    _dyn._eq1_kernel,
    _dyn._axpy12,
    _dyn._rk4_kernel,
    _ground.apply_ground,
    _smc._adaptive_gain,
    _smc._smc_position_kernel,
    _smc._smc_attitude_kernel,
    _smc._smc_kernel,
    _base.attitude_from_u,
    _pid.pid_update,
    _pid.lowpass_alpha,
    _pid._pid_axis,
    _pid.euler_rates,
    _pid._attitude_params,
    _pid._pid_attitude_kernel,
    _pid._acc_limits_f,
    _pid.thrust_and_attitude,
    _pid._pid_position_kernel,
    _pid._pid_rate_kernel,
    _pid._clip_tau,
    _pid._pid_position_controller_kernel,
    _pid._pid_rate_controller_kernel,
)

if _numba is not None:
    for _fn in _SHARED_KERNELS:
        _register_jitable(_fn)  # returns _fn itself: the Python API keeps calling the same object


@dataclass(frozen=True)
class NoiseSpec:
    """White noise (std per component) on the state the controller sees; all 0 = noise-free.

    Defaults for the benchmark: position 0.1 m (Table 1 baro), velocity
    0.05 m/s, attitude 0.005 rad, rates 0.01 rad/s (Table 1 gyro).
    """

    position: float = 0.1
    velocity: float = 0.05
    attitude: float = 0.005
    rates: float = 0.01

    def vector(self) -> np.ndarray:
        return np.repeat([self.position, self.velocity, self.attitude, self.rates], 3).astype(float)


@dataclass(frozen=True)
class PreparedFlight:
    """What is the same for every particle: timing, vehicle, tabulated references and environment."""

    scenario: Scenario
    x0: np.ndarray  # (12,)
    n_phys: int
    ratio: int
    dt: float
    vp: tuple  # pack_vehicle
    t: np.ndarray  # (n_ctrl,) control-step times
    sp_tab: np.ndarray  # (n_ctrl, 12): x y z vx vy vz ax ay az yaw yaw_rate yaw_accel
    env_tab: np.ndarray  # (n_phys, 9) or (1, 9) when constant
    #: Control steps by which the outer (position) law lags the plant: a link's round trip
    #: (telemetry down, setpoint up) as :class:`px4_smc.offboard.laws.DelayedOuter` models it.
    outer_delay_steps: int = 0

    @property
    def n_ctrl(self) -> int:
        return int(self.t.size)


@dataclass
class FastResult:
    """One fast flight, sampled at every control step (as :class:`px4_smc.simulate.SimResult`)."""

    t: np.ndarray
    state: np.ndarray
    tau: np.ndarray
    setpoint: np.ndarray  # (N, 4): des_x, des_y, des_z, des_psi
    diverged: bool


def prepare_flight(scenario: Scenario, cfg: Config, duration: float | None = None,
                   outer_delay: float = 0.0) -> PreparedFlight:
    """Tabulate a scenario for :func:`fly` (same timing rules as :func:`px4_smc.simulate.simulate`).

    ``outer_delay`` (s, rounded to control steps): the round trip over which the outer
    law sees the vehicle, as a MAVLink link adds it (0: the paper's in-process loop).
    """
    if not (math.isfinite(outer_delay) and 0.0 <= outer_delay <= 1.0):
        raise ValueError(f"outer_delay: expected 0 <= s <= 1, got {outer_delay!r}")
    sim = cfg.simulation
    duration = scenario.duration if duration is None else float(duration)
    dt = 1.0 / sim.physics_rate
    ratio = max(1, int(round(sim.physics_rate / sim.control_rate)))
    n_phys = int(round(duration / dt))
    n_ctrl = (n_phys + ratio - 1) // ratio
    home = (cfg.home.init_north, cfg.home.init_east, cfg.home.init_down)
    x0 = _dyn.initial_state(tuple(a + b for a, b in zip(home, scenario.start)))

    t = np.arange(n_ctrl) * (ratio * dt)
    sp_tab = np.empty((n_ctrl, 12))
    for j in range(n_ctrl):
        sp = reference(scenario, j * ratio * dt)
        sp_tab[j] = (*sp.position, *sp.velocity, *sp.acceleration, sp.yaw, sp.yaw_rate, sp.yaw_accel)

    wind_model = WindModel(cfg.wind, scenario.wind)
    if wind_model.has_gust:
        raise ValueError("fast rollout: stochastic wind gusts (Table 3 deviation) are not supported; "
                         "set the wind *_dev to 0 or use px4_smc.simulate")
    disturbed = not scenario.disturbances.force.is_zero or not scenario.disturbances.torque.is_zero
    steady = not np.any(wind_model.steady) and _profile_is_zero(scenario.wind)
    if steady and not disturbed:
        env_tab = np.zeros((1, 9))
    else:
        env_tab = np.zeros((n_phys, 9))
        for k in range(n_phys):
            tk = k * dt
            env_tab[k, 0:3] = wind_model.at(tk)
            if disturbed:
                env_tab[k, 3:6] = scenario.disturbances.force.at(tk)
                env_tab[k, 6:9] = scenario.disturbances.torque.at(tk)
    return PreparedFlight(scenario, x0, n_phys, ratio, dt, _dyn.pack_vehicle(cfg.vehicle, cfg.home.gravity),
                          t, sp_tab, env_tab, int(round(outer_delay / (ratio * dt))))


def _profile_is_zero(profile: Any) -> bool:
    z = getattr(profile, "is_zero", None)
    if z is not None:
        return bool(z)
    return not np.any(profile.at(0.0))


# --------------------------------------------------------------------------- the loop


def _make_loop(ctrl: Callable[..., Any]) -> Callable[..., Any]:
    """The closed loop of :func:`px4_smc.simulate.simulate` around one controller kernel."""
    rk4, mix, ground = _dyn._rk4_kernel, _mixer._mixer_kernel, _ground.apply_ground
    pmin, pmax = _dyn.VP_PMIN, _dyn.VP_PMAX
    limit = _dyn.DIVERGENCE_LIMIT

    def loop(x0, n_phys, ratio, dt, gk, vp, sp_tab, env_tab, noise, n_cstate, S, TAU, delay):
        state = x0.copy()
        cs = np.zeros(n_cstate)
        motors = np.zeros(4)
        est = np.zeros(12)
        seen = np.zeros((delay + 1, 12))  # the last delay + 1 states seen, for an outer loop over a link
        dt_ctrl = ratio * dt
        noisy = noise.shape[0] > 0
        env_const = env_tab.shape[0] == 1
        j = 0
        diverged = False
        for k in range(n_phys):
            if k % ratio == 0:
                for i in range(12):
                    est[i] = state[i] + noise[j, i] if noisy else state[i]
                if delay == 0:
                    tau = ctrl(gk, vp, cs, est, sp_tab[j], est, dt_ctrl)
                else:  # the outer law runs on what it saw ``delay`` steps ago (before that: the first)
                    for i in range(12):
                        seen[j % (delay + 1), i] = est[i]
                    jo = j - delay if j >= delay else 0
                    tau = ctrl(gk, vp, cs, seen[jo % (delay + 1)], sp_tab[jo], est, dt_ctrl)
                v = mix(tau[0], tau[1], tau[2], tau[3], vp[pmin], vp[pmax], True)
                motors[0], motors[1], motors[2], motors[3] = v[0], v[1], v[2], v[3]
                for i in range(12):
                    S[j, i] = state[i]
                TAU[j, 0], TAU[j, 1], TAU[j, 2], TAU[j, 3] = tau[0], tau[1], tau[2], tau[3]
                j += 1
            env = env_tab[0] if env_const else env_tab[k]
            nxt = rk4(state, motors, dt, vp, env)
            for i in range(12):
                state[i] = nxt[i]
            state = ground(state, 0.0)
            finite = True
            for i in range(12):
                if not math.isfinite(state[i]):
                    finite = False
            if not (finite and abs(state[0]) + abs(state[1]) + abs(state[2]) < limit):
                diverged = True
                break
        return j, diverged

    return loop


@dataclass(frozen=True)
class _Kernel:
    loop: Callable[..., Any]
    n_state: int
    pack: Callable[[Any], tuple]


#: controller name -> (scalar controller kernel, its state size, gains -> tuple)
CONTROLLER_KERNELS: dict[str, tuple[Callable[..., Any], int, Callable[[Any], tuple]]] = {
    "smc": (_smc._smc_kernel, 8, _smc.pack_smc_gains),
    "pid-position": (_pid._pid_position_controller_kernel, 20, _pid.pack_pid_gains),
    "pid-rate": (_pid._pid_rate_controller_kernel, 29, _pid.pack_pid_gains),
}

_COMPILED: dict[str, _Kernel] = {}


def controller_kernel(controller: str) -> _Kernel:
    """The (compiled when possible) loop for ``controller``; compiled once per process."""
    k = _COMPILED.get(controller)
    if k is None:
        if controller not in CONTROLLER_KERNELS:
            raise ValueError(f"fast rollout: no scalar kernel for controller {controller!r} "
                             f"(have: {', '.join(CONTROLLER_KERNELS)})")
        ctrl, n_state, pack = CONTROLLER_KERNELS[controller]
        if _numba is not None:
            _register_jitable(ctrl)
            loop = _numba.njit(nogil=True)(_make_loop(ctrl))
        else:
            loop = _make_loop(ctrl)
        k = _COMPILED[controller] = _Kernel(loop, n_state, pack)
    return k


def pack_gains(controller: str, gains: Any) -> tuple:
    """A gains dataclass as the tuple the controller kernel takes."""
    return tuple(float(x) for x in controller_kernel(controller).pack(gains))


def fly(prep: PreparedFlight, controller: str, gains: Any, noise: NoiseSpec | None = None,
        seed: int = 0) -> FastResult:
    """One fast closed-loop flight.

    Parameters
    ----------
    prep : PreparedFlight
        From :func:`prepare_flight`.
    controller : str
        A key of :data:`CONTROLLER_KERNELS` ("smc", "pid-position", "pid-rate").
    gains : dataclass or tuple
        The controller's gains (e.g. :class:`~px4_smc.control.smc.SmcGains`) or its packed tuple.
    noise : NoiseSpec, optional
        White noise on the state the controller sees (None: noise-free).
    seed : int
        Noise seed (numpy ``default_rng``).

    Returns
    -------
    FastResult
        Rows up to where the flight stopped; ``diverged`` as in ``simulate``.
    """
    kern = controller_kernel(controller)
    gk = gains if isinstance(gains, tuple) else pack_gains(controller, gains)
    n = prep.n_ctrl
    if noise is None:
        nz = np.zeros((0, 12))
    else:
        nz = np.random.default_rng(seed).standard_normal((n, 12)) * noise.vector()
    S = np.empty((n, 12))
    TAU = np.empty((n, 4))
    j, diverged = kern.loop(prep.x0, prep.n_phys, prep.ratio, prep.dt, gk, prep.vp, prep.sp_tab,
                            prep.env_tab, nz, kern.n_state, S, TAU, int(prep.outer_delay_steps))
    sp = prep.sp_tab[:j][:, [0, 1, 2, 9]]
    return FastResult(t=prep.t[:j].copy(), state=S[:j], tau=TAU[:j], setpoint=sp, diverged=bool(diverged))

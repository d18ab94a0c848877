"""The fast rollout: one closed-loop flight (plant at 1 kHz + controller + six DOB), compiled.

Nothing here re-states a law, the plant or the loop's rules. The loop below steps on the stepping
core (:mod:`px4_smc.sim`: its :class:`~px4_smc.sim.timing.Timing`, the plant step
:func:`~px4_smc.sim.step.plant_step`, the divergence policy :func:`~px4_smc.sim.step.diverged`, the
environment of :func:`~px4_smc.sim.env.environment_table` at every physics step, the motors held
between control steps) and calls the scalar kernels that the readable API itself runs
(:func:`px4_smc.model.mixer._mixer_kernel`, :func:`px4_smc.control.smc._smc_kernel`, the adaptive
SMC's :func:`px4_smc.control.asmc._asmc_kernel` (the SMC's cores on adapted gains), the PID
baselines' :func:`px4_smc.control.pid._pid_position_controller_kernel` and
:func:`~px4_smc.control.pid._pid_rate_controller_kernel`, and what they call); with numba
installed those very function objects are registered as jit-able (:mod:`px4_smc.sim.kernels`) and
the loop is compiled with ``numba.njit``; without numba the same loop runs as plain
Python (slow, but the same numbers). ``tests/test_fast_rollout.py`` holds the
loop to :func:`px4_smc.simulate.simulate`, which runs :func:`px4_smc.sim.loop.run`.

Differences from :func:`~px4_smc.simulate.simulate`, on purpose:

* the controller sees the true state, optionally plus seeded white noise
  (:class:`NoiseSpec`) instead of the sensor chain + EKF;
* references, wind and force / torque disturbances are tabulated once per
  scenario (they are the same for every particle); stochastic gusts are not
  supported (a :class:`ValueError` says so);
* only the state and the applied virtual controls are recorded.

With a PX4 airframe (``prepare_flight(..., airframe=...)``) the loop is the one of
``simulate --airframe`` / ``fly --airframe``: the outer SMC (:func:`px4_smc.control.smc._smc_position_kernel`)
or the adaptive SMC's (:func:`px4_smc.control.asmc._asmc_position_kernel`), built for the node's profile of
the airframe, at the telemetry rate as
:class:`px4_smc.control.wrappers.OuterAtRate` steps it, PX4's attitude + rate loop
(:func:`px4_smc.control.px4_attitude._px4_attitude_kernel`, the kernel the fake vehicle's
compiled path runs) with the airframe's logged parameters every control step, the node's
thrust model, PX4's allocation (:func:`px4_smc.model.px4_airframe._allocate_kernel`, its
saturation fed back to the rate integrators), the rotor lag and the airframe's linear drag
(:func:`~px4_smc.model.px4_airframe._drag_kernel`) on the airframe's vehicle.
``tests/test_fast_rollout.py`` holds it to :func:`px4_smc.simulate.simulate` with the airframe.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..control import asmc as _asmc
from ..control import base as _base
from ..control import observer as _observer
from ..control import pid as _pid
from ..control import px4_attitude as _att
from ..control import smc as _smc
from ..frames import euler_to_quat
from ..model import dynamics as _dyn
from ..model import mixer as _mixer
from ..model import px4_airframe as _airframe
from ..model.wind import WindModel
from ..params import Config
from ..scenarios import Scenario, reference
from ..sim import env as _env
from ..sim import kernels as _kernels  # registers every kernel the loops reach (numba optional: px4_smc.jit)
from ..sim import step as _step
from ..sim.timing import Timing

_numba = _kernels.numba
_register_jitable = _kernels.register
_compiled = _kernels.compiled

__all__ = [
    "NoiseSpec",
    "noise_table",
    "PreparedFlight",
    "Px4Inner",
    "FastResult",
    "prepare_flight",
    "fly",
    "fly_batch",
    "batch_available",
    "batch_threads",
    "controller_kernel",
    "pack_gains",
    "numba_available",
    "CONTROLLER_KERNELS",
]



def numba_available() -> bool:
    """True when the loop is compiled (numba importable and not disabled): :func:`px4_smc.sim.kernels.available`."""
    return _kernels.available()


def batch_available() -> bool:
    """True when :func:`fly_batch` flies a batch in one compiled, parallel call (numba present)."""
    return _numba is not None


def batch_threads(threads: int | None = None) -> int:
    """The threads :func:`fly_batch` flies on when asked for ``threads`` (None: numba's current
    count); at most numba's ``NUMBA_NUM_THREADS`` (one per core by default), 1 without numba."""
    if _numba is None:
        return 1
    n = _numba.get_num_threads() if threads is None else int(threads)
    return max(1, min(n, _numba.config.NUMBA_NUM_THREADS))


#: The gust recursion, compiled (registered and compiled where every kernel is: px4_smc.sim.kernels).
_GUST_RECURSION = _kernels.GUST_RECURSION


@dataclass(frozen=True)
class NoiseSpec:
    """Noise (std per component) on the state the controller sees; all 0 = noise-free.

    Each group is white by default, or a first-order Gauss-Markov process with the group's
    correlation time ``*_tau`` (s) and the same stationary std: the estimate error of a filter
    wanders slowly, it does not jump every control step. Defaults for the benchmark: white,
    position 0.1 m (Table 1 baro), velocity 0.05 m/s, attitude 0.005 rad, rates 0.01 rad/s
    (Table 1 gyro). :meth:`ekf_like` is the error of this project's EKF as measured.
    """

    position: float = 0.1
    velocity: float = 0.05
    attitude: float = 0.005
    rates: float = 0.01
    position_tau: float = 0.0
    velocity_tau: float = 0.0
    attitude_tau: float = 0.0
    rates_tau: float = 0.0

    def vector(self) -> np.ndarray:
        return np.repeat([self.position, self.velocity, self.attitude, self.rates], 3).astype(float)

    def tau_vector(self) -> np.ndarray:
        return np.repeat([self.position_tau, self.velocity_tau, self.attitude_tau, self.rates_tau], 3).astype(float)

    def scaled(self, k: float) -> "NoiseSpec":
        """Every std times ``k`` (the correlation times kept)."""
        from dataclasses import replace as _replace

        return _replace(self, position=self.position * k, velocity=self.velocity * k,
                        attitude=self.attitude * k, rates=self.rates * k)

    @classmethod
    def ekf_like(cls) -> "NoiseSpec":
        """The estimate error of ``simulate --estimator ekf`` (Table 1 sensors), as Gauss-Markov groups.

        Measured by ``python scripts/fit_estimate_noise.py`` (the step scenario, tuned SMC, seeds
        1-4, after the first 2 s): RMS std over each group's three components and the correlation
        time of their mean lag-one autocorrelation at the control rate.
        """
        return cls(position=0.0060, velocity=0.0064, attitude=0.0009, rates=0.0088,
                   position_tau=4.5, velocity_tau=3.18, attitude_tau=1.79, rates_tau=0.0124)


def noise_table(noise: NoiseSpec, n: int, dt: float, seed: int) -> np.ndarray:
    """(n, 12) noise at the control steps ``dt`` (s) apart, seeded (numpy ``default_rng``).

    White groups are the draws times their std (as before correlation times existed, bit for
    bit); a group with ``*_tau > 0`` is the stationary AR(1) ``e_k = a e_(k-1) + sqrt(1 - a^2) std n_k``,
    ``a = exp(-dt / tau)``, started in its stationary distribution.
    """
    nz = np.random.default_rng(seed).standard_normal((n, 12)) * noise.vector()
    tau = noise.tau_vector()
    if np.any(tau > 0.0) and n > 1:
        a = np.where(tau > 0.0, np.exp(-dt / np.where(tau > 0.0, tau, 1.0)), 0.0)
        kick = nz[1:] * np.sqrt(1.0 - a * a)
        _AR1(a, kick, nz)
    return nz


def _ar1_columns(a: np.ndarray, kick: np.ndarray, out: np.ndarray) -> None:
    """``out[k, i] = a[i] out[k-1, i] + kick[k-1, i]`` for columns with ``a[i] > 0``, in place."""
    for i in range(out.shape[1]):
        if a[i] > 0.0:
            for k in range(1, out.shape[0]):
                out[k, i] = a[i] * out[k - 1, i] + kick[k - 1, i]


_AR1 = _compiled(_ar1_columns)  # compiled on first use

@dataclass(frozen=True)
class Px4Inner:
    """PX4's inner loop and a PX4 airframe for the rollout (what ``simulate --airframe`` flies).

    ``vp`` of the :class:`PreparedFlight` is then the airframe's vehicle (the plant); the outer law
    is built for ``vp_outer``, the node's profile of the airframe.
    """

    airframe: str
    pk: tuple  # pack_px4_attitude_params of the airframe's attitude params
    alloc: np.ndarray  # (4, 4) PX4's allocation matrix
    alloc_pinv: np.ndarray  # (4, 4) its pseudo-inverse
    thr_mdl_fac: float
    motor_alpha: float  # rotor lag over one control period
    linear_drag: float
    linear_rot_drag: float
    vp_outer: tuple  # pack_vehicle of the profile's vehicle
    thrust_scale: float  # the node's thrust model: u = scale * (tau_T - 1)
    outer_rate: float  # Hz, the node's telemetry rate
    profile: Any = None  # the VehicleProfile (dependent gains are derived for its vehicle)
    command_delay_steps: int = 0  # the airframe's command delay, control steps (Px4Airframe.command_delay)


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
    #: (telemetry down, setpoint up) as :class:`px4_smc.control.wrappers.DelayedOuter` models it.
    outer_delay_steps: int = 0
    #: PX4's inner loop on a PX4 airframe (None: the paper's controller on the paper's plant).
    px4: Px4Inner | None = None
    #: pack_vehicle of the laws' model when it is not the plant (``plant.*`` overrides); None: ``vp``.
    vp_law: tuple | None = None

    @property
    def law_vp(self) -> tuple:
        """The vehicle the law's kernel is given (its model), ``vp`` unless the plant differs."""
        return self.vp if self.vp_law is None else self.vp_law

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


def px4_inner(airframe: Any, cfg: Config, outer_rate: float = 100.0) -> Px4Inner:
    """:class:`Px4Inner` of a PX4 airframe (name, file or Px4Airframe) as ``simulate --airframe`` flies it."""
    from ..offboard.profile import profile_for_airframe, thrust_scale

    af = airframe if isinstance(airframe, _airframe.Px4Airframe) else _airframe.load_airframe(airframe)
    if af.allocation.shape[0] != 4:
        raise ValueError(f"airframe {af.name}: the plant has 4 rotors, the airframe {af.allocation.shape[0]}")
    if not (math.isfinite(outer_rate) and outer_rate > 0):
        raise ValueError(f"outer_rate: expected a rate > 0 (Hz), got {outer_rate!r}")
    profile = profile_for_airframe(af)
    dt_ctrl = Timing.from_config(cfg.simulation).dt_ctrl  # the control period simulate() holds the lag over
    hover = af.px4.get(profile.hover_param) if profile.hover_param else None
    return Px4Inner(af.name, _att.pack_px4_attitude_params(_att.airframe_attitude_params(af)),
                    np.ascontiguousarray(af.allocation, dtype=float),
                    np.ascontiguousarray(af.allocation_pinv, dtype=float), float(af.px4.get("THR_MDL_FAC", 0.0)),
                    af.motor_alpha(dt_ctrl), af.linear_drag, af.linear_rot_drag,
                    _dyn.pack_vehicle(profile.vehicle, cfg.home.gravity),
                    thrust_scale(profile, cfg.home.gravity, hover), float(outer_rate), profile,
                    command_delay_steps=af.command_delay_steps(dt_ctrl))


def prepare_flight(scenario: Scenario, cfg: Config, duration: float | None = None,
                   outer_delay: float = 0.0, airframe: Any = None, outer_rate: float = 100.0,
                   seed: int | None = None) -> PreparedFlight:
    """Tabulate a scenario for :func:`fly` (same timing rules as :func:`px4_smc.simulate.simulate`).

    ``outer_delay`` (s, rounded to control steps): the round trip over which the outer
    law sees the vehicle, as a MAVLink link adds it (0: the paper's in-process loop).
    ``airframe`` (name, file or Px4Airframe): fly it with PX4's inner loop, the outer law at
    ``outer_rate`` Hz (see the module docstring). ``seed``: the gust seed when the wind has a
    Table 3 deviation, the gust tabulated as ``simulate(..., seed=seed)`` draws it (it depends
    on time alone); without a seed such a wind is refused.
    """
    if not (math.isfinite(outer_delay) and 0.0 <= outer_delay <= 1.0):
        raise ValueError(f"outer_delay: expected 0 <= s <= 1, got {outer_delay!r}")
    px4 = None
    if airframe is not None:
        px4 = px4_inner(airframe, cfg, outer_rate)
        af = airframe if isinstance(airframe, _airframe.Px4Airframe) else _airframe.load_airframe(airframe)
        from dataclasses import replace as _replace
        cfg = _replace(cfg, vehicle=af.vehicle)
    duration = scenario.duration if duration is None else float(duration)
    timing = Timing.from_config(cfg.simulation, duration)
    n_phys, ratio, dt, n_ctrl = timing.n_phys, timing.ratio, timing.dt, timing.n_ctrl
    home = (cfg.home.init_north, cfg.home.init_east, cfg.home.init_down)
    x0 = _dyn.initial_state(tuple(a + b for a, b in zip(home, scenario.start)))
    t = np.arange(n_ctrl) * timing.dt_ctrl
    sp_tab = _reference_table(scenario, n_ctrl, ratio, dt)
    if WindModel(cfg.wind, scenario.wind).has_gust and seed is None:
        raise ValueError("fast rollout: stochastic wind gusts (Table 3 deviation) need a seed; "
                         "pass prepare_flight(..., seed=...) or use px4_smc.simulate")
    # the environment at every physics step, as simulate() flies it (the gust as simulate(seed=seed) draws it)
    env_tab = _env.environment_table(scenario, cfg.wind, n_phys, dt,
                                     None if seed is None else np.random.default_rng(seed))
    # the RK4 plant flies cfg.plant; the law keeps its model (with an airframe, the PX4 loop's vp_outer)
    vp_law = (_dyn.pack_vehicle(cfg.vehicle, cfg.home.gravity) if cfg.plant_overrides and px4 is None else None)
    return PreparedFlight(scenario, x0, n_phys, ratio, dt, _dyn.pack_vehicle(cfg.plant, cfg.home.gravity),
                          t, sp_tab, env_tab, int(round(outer_delay / (ratio * dt))), px4, vp_law)


@functools.lru_cache(maxsize=16)
def _reference_table(scenario: Scenario, n_ctrl: int, ratio: int, dt: float) -> np.ndarray:
    """(n_ctrl, 12) references at the control steps (read-only: shared by every flight of a scenario)."""
    sp_tab = np.empty((n_ctrl, 12))
    for j in range(n_ctrl):
        sp = reference(scenario, j * ratio * dt)
        sp_tab[j] = (*sp.position, *sp.velocity, *sp.acceleration, sp.yaw, sp.yaw_rate, sp.yaw_accel)
    sp_tab.flags.writeable = False
    return sp_tab


# --------------------------------------------------------------------------- the loop


def _make_loop(ctrl: Callable[..., Any]) -> Callable[..., Any]:
    """The closed loop of :func:`px4_smc.simulate.simulate` around one controller kernel."""
    plant_step, has_diverged, mix = _step.plant_step, _step.diverged, _mixer._mixer_kernel
    pmin, pmax = _dyn.VP_PMIN, _dyn.VP_PMAX
    limit = _step.DIVERGENCE_LIMIT

    def loop(x0, n_phys, ratio, dt, gk, vp, vpl, sp_tab, env_tab, noise, n_cstate, S, TAU, delay):
        # vp: the plant (RK4, the mixer's PWM range); vpl: the law's model of it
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
                    tau = ctrl(gk, vpl, cs, est, sp_tab[j], est, dt_ctrl)
                else:  # the outer law runs on what it saw ``delay`` steps ago (before that: the first)
                    for i in range(12):
                        seen[j % (delay + 1), i] = est[i]
                    jo = j - delay if j >= delay else 0
                    tau = ctrl(gk, vpl, cs, seen[jo % (delay + 1)], sp_tab[jo], est, dt_ctrl)
                v = mix(tau.thrust, tau.pitch, tau.roll, tau.yaw, vp[pmin], vp[pmax], True)
                motors[0], motors[1], motors[2], motors[3] = v[0], v[1], v[2], v[3]
                for i in range(12):
                    S[j, i] = state[i]
                TAU[j, 0], TAU[j, 1], TAU[j, 2], TAU[j, 3] = tau.thrust, tau.pitch, tau.roll, tau.yaw
                j += 1
            plant_step(state, motors, dt, vp, env_tab[0] if env_const else env_tab[k])
            if has_diverged(state, limit):
                diverged = True
                break
        return j, diverged

    return loop


def _px4_outer_smc(gk, vp, obs, kh, est, ref, dt):
    """The outer SMC (:func:`px4_smc.control.smc._smc_position_kernel`) in the adaptive SMC's calling
    convention (:func:`px4_smc.control.asmc._asmc_position_kernel`): ``kh`` passed through unused, so
    one PX4 loop steps either law."""
    return _smc._smc_position_kernel(gk, vp, obs, est, ref, dt), kh


#: controller -> its outer law as PX4's inner loop steps it: (gk, vp, obs, kh, est, ref, dt)
#: -> (SmcPositionOut, AsmcPositionGains) (the SMC carries ``kh`` unused)
PX4_OUTER_LAWS: dict[str, Callable[..., Any]] = {"smc": _px4_outer_smc, "asmc": _asmc._asmc_position_kernel}
_register_jitable(_px4_outer_smc)


def _px4_controller(controller: str) -> None:
    """ValueError unless PX4's inner loop flies ``controller``'s outer law (:data:`PX4_OUTER_LAWS`)."""
    if controller not in PX4_OUTER_LAWS:
        raise ValueError(f"fast rollout: PX4's inner loop flies the outer law of {', '.join(PX4_OUTER_LAWS)}, "
                         f"not {controller!r}")


def _make_px4_loop(controller: str = "smc") -> Callable[..., Any]:
    """The closed loop of :func:`px4_smc.simulate.simulate` with an airframe, around ``controller``'s outer
    law (:data:`PX4_OUTER_LAWS`)."""
    plant_step, has_diverged = _step.plant_step, _step.diverged
    outer_law, inner_law = PX4_OUTER_LAWS[controller], _att._px4_attitude_kernel
    gains0 = _asmc.AsmcPositionGains
    rate_state = _att.Px4RateState
    observers = _observer.ForceObservers
    kinematics, reference = _base.kinematics_from, _base.reference_from
    allocate, drag = _airframe._allocate_kernel, _airframe._drag_kernel
    e2q = euler_to_quat
    limit = _step.DIVERGENCE_LIMIT
    vm, vjx, vjy, vjz = _dyn.VP_M, _dyn.VP_JX, _dyn.VP_JY, _dyn.VP_JZ

    def loop(x0, n_phys, ratio, dt, gk, vp, sp_tab, env_tab, noise, S, TAU, pk, A, P, fac, alpha, kdv, kdw,
             vpo, scale, period, delay_steps, cmd_delay):
        state = x0.copy()
        motors = np.zeros(4)
        mcmd = np.zeros(4)
        # the airframe's command delay (px4_smc.model.px4_airframe.CommandDelay): a ring of the last
        # cmd_delay + 1 allocations, the first one filling it
        qbuf = np.empty((cmd_delay + 1, 4))
        est = np.zeros(12)
        eo = np.zeros(9)
        env = np.zeros(9)
        dt_ctrl = ratio * dt
        noisy = noise.shape[0] > 0
        env_const = env_tab.shape[0] == 1
        has_drag = kdv != 0.0 or kdw != 0.0
        # the outer law as OuterAtRate holds it: its state, held target, clocks
        obs = observers(0.0, 0.0, 0.0, False)
        kh = gains0(0.0, 0.0, 0.0, 0.0, 0.0)  # the ASMC's adapted gains (the law starts them on its floors)
        have = False
        clock = last = next_due = 0.0
        des_phi = des_theta = des_psi = yaw_ff = 0.0
        tau_t = 1.0
        # PX4's rate loop: integrals, previous rates, yaw-torque filter, allocator saturation
        i0 = i1 = i2 = 0.0
        pp = pq = pr = 0.0
        has_prev = False
        yf = 0.0
        s0 = s1 = s2 = 0.0
        f0 = f1 = f2 = t0 = t1 = t2 = 0.0
        j = 0
        diverged = False
        for k in range(n_phys):
            row = env_tab[0] if env_const else env_tab[k]
            if k % ratio == 0:
                for i in range(12):
                    est[i] = state[i] + noise[j, i] if noisy else state[i]
                sp = sp_tab[j]
                clock = clock + dt_ctrl if have else 0.0
                if not have or clock + 1e-9 >= next_due:
                    law_dt = clock - last if have else dt_ctrl
                    # DelayedOuter around OuterAtRate: the law sees the estimate and reference of
                    # ``delay_steps`` control steps ago (the first pair until there are that many)
                    jd = j - delay_steps if j >= delay_steps else 0
                    if jd == j:
                        for i in range(9):
                            eo[i] = est[i]
                    else:
                        for i in range(9):
                            eo[i] = S[jd, i] + noise[jd, i] if noisy else S[jd, i]
                    so = sp_tab[jd]
                    o, kh = outer_law(gk, vpo, obs, kh, kinematics(eo), reference(so), law_dt)
                    des_phi, des_theta, tau_t = o.des_phi, o.des_theta, o.tau_thrust
                    obs = observers(o.z_x, o.z_y, o.z_z, True)
                    des_psi, yaw_ff = so[9], so[10]
                    last = clock
                    next_due = (math.floor(clock / period + 1e-6) + 1.0) * period
                    have = True
                q = e2q(est[6], est[7], est[8])
                qd = e2q(des_phi, des_theta, des_psi)
                if not has_prev:
                    pp, pq, pr = est[9], est[10], est[11]
                a = inner_law(pk, (q[0], q[1], q[2], q[3]), (est[9], est[10], est[11]),
                              (qd[0], qd[1], qd[2], qd[3]), yaw_ff, rate_state(i0, i1, i2, pp, pq, pr, yf, s0, s1, s2),
                              dt_ctrl)
                i0, i1, i2, yf = a.i_roll, a.i_pitch, a.i_yaw, a.yaw_torque
                pp, pq, pr = est[9], est[10], est[11]
                has_prev = True
                thrust = scale * (tau_t - 1.0)
                thrust = 0.0 if thrust < 0.0 else (1.0 if thrust > 1.0 else thrust)
                s0, s1, s2 = allocate(A, P, a.u_roll, a.u_pitch, a.u_yaw, thrust, fac, mcmd)
                if cmd_delay > 0:
                    if j == 0:
                        for r in range(cmd_delay + 1):
                            for i in range(4):
                                qbuf[r, i] = mcmd[i]
                    for i in range(4):
                        qbuf[j % (cmd_delay + 1), i] = mcmd[i]
                    rd = (j + 1) % (cmd_delay + 1)
                    for i in range(4):
                        motors[i] += alpha * (qbuf[rd, i] - motors[i])
                else:
                    for i in range(4):
                        motors[i] += alpha * (mcmd[i] - motors[i])
                if has_drag:  # held over the control period
                    d = drag(kdv, kdw, vp[vm], vp[vjx], vp[vjy], vp[vjz], state[3], state[4], state[5],
                             row[0], row[1], row[2], state[9], state[10], state[11])
                    f0, f1, f2, t0, t1, t2 = d[0], d[1], d[2], d[3], d[4], d[5]
                for i in range(12):
                    S[j, i] = state[i]
                TAU[j, 0], TAU[j, 1], TAU[j, 2], TAU[j, 3] = 1.0 + thrust, a.tau_pitch, a.tau_roll, a.tau_yaw
                j += 1
            for i in range(9):
                env[i] = row[i]
            env[3] += f0
            env[4] += f1
            env[5] += f2
            env[6] += t0
            env[7] += t1
            env[8] += t2
            plant_step(state, motors, dt, vp, env)
            if has_diverged(state, limit):
                diverged = True
                break
        return j, diverged

    return loop


_PX4_LOOP: dict[str, Callable[..., Any]] = {}


def px4_loop(controller: str = "smc") -> Callable[..., Any]:
    """The (compiled when possible) loop of the PX4 inner loop on an airframe around ``controller``'s outer
    law; compiled once per process and controller."""
    _px4_controller(controller)
    if controller not in _PX4_LOOP:
        _PX4_LOOP[controller] = _compiled(_make_px4_loop(controller))
    return _PX4_LOOP[controller]


@dataclass(frozen=True)
class _Kernel:
    loop: Callable[..., Any]
    n_state: int
    pack: Callable[[Any], tuple]


#: controller name -> (scalar controller kernel, its state size, gains -> tuple)
CONTROLLER_KERNELS: dict[str, tuple[Callable[..., Any], int, Callable[[Any], tuple]]] = {
    "smc": (_smc._smc_kernel, _smc.SMC_CS_SIZE, _smc.pack_smc_gains),
    "pid-position": (_pid._pid_position_controller_kernel, _pid.PP_CS_SIZE, _pid.pack_pid_gains),
    "pid-rate": (_pid._pid_rate_controller_kernel, _pid.PR_CS_SIZE, _pid.pack_pid_gains),
    "asmc": (_asmc._asmc_kernel, _asmc.ASMC_CS_SIZE, _asmc.pack_asmc_gains),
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
        _register_jitable(ctrl)  # a law registered after px4_smc.sim.kernels was imported
        loop = _compiled(_make_loop(ctrl))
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
        A key of :data:`CONTROLLER_KERNELS` ("smc", "pid-position", "pid-rate", "asmc").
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
        nz = noise_table(noise, n, prep.ratio * prep.dt, seed)
    S = np.empty((n, 12))
    TAU = np.empty((n, 4))
    if prep.px4 is not None:
        x = prep.px4
        j, diverged = px4_loop(controller)(prep.x0, prep.n_phys, prep.ratio, prep.dt, gk, prep.vp, prep.sp_tab, prep.env_tab,
                                 nz, S, TAU, x.pk, x.alloc, x.alloc_pinv, x.thr_mdl_fac, x.motor_alpha,
                                 x.linear_drag, x.linear_rot_drag, x.vp_outer, x.thrust_scale, 1.0 / x.outer_rate,
                                 int(prep.outer_delay_steps), int(x.command_delay_steps))
        sp = prep.sp_tab[:j][:, [0, 1, 2, 9]]
        return FastResult(t=prep.t[:j].copy(), state=S[:j], tau=TAU[:j], setpoint=sp, diverged=bool(diverged))
    j, diverged = kern.loop(prep.x0, prep.n_phys, prep.ratio, prep.dt, gk, prep.vp, prep.law_vp, prep.sp_tab,
                            prep.env_tab, nz, kern.n_state, S, TAU, int(prep.outer_delay_steps))
    sp = prep.sp_tab[:j][:, [0, 1, 2, 9]]
    return FastResult(t=prep.t[:j].copy(), state=S[:j], tau=TAU[:j], setpoint=sp, diverged=bool(diverged))



# --------------------------------------------------------------------------- a batch of flights


def _make_guard(loop: Callable[..., Any]) -> Callable[..., Any]:
    """``loop`` with any exception of a lane turned into a flag (a ``try`` in the ``prange`` body
    itself would make numba run the batch serially)."""

    def guarded(*args):
        try:
            j, d = loop(*args)
            return j, d, False
        except Exception:  # noqa: BLE001 - the caller re-flies the lane on the per-flight path
            return 0, True, True

    return guarded


def _make_batch(loop: Callable[..., Any]) -> Callable[..., Any]:
    """One call flying a batch of particles (one lane each) through the per-flight ``loop``.

    Every lane runs the very loop :func:`fly` runs (same compiled arithmetic, so the same
    numbers); ``prange`` spreads the lanes over the cores. ``noise`` is (1 or P, n, 12).
    """
    guarded = _numba.njit(nogil=True)(_make_guard(loop))

    def batch(x0, n_phys, ratio, dt, GK, vp, vpl, sp_tab, env_tab, noise, n_cstate, S, TAU, delay, J, D, E):
        shared = noise.shape[0] == 1
        for i in _numba.prange(GK.shape[0]):
            nz = noise[0] if shared else noise[i]
            j, d, e = guarded(x0, n_phys, ratio, dt, GK[i], vp, vpl, sp_tab, env_tab, nz, n_cstate, S[i], TAU[i],
                              delay)
            J[i], D[i], E[i] = j, d, e

    return _numba.njit(parallel=True, nogil=True)(batch)


def _make_px4_batch(loop: Callable[..., Any]) -> Callable[..., Any]:
    """As :func:`_make_batch` for the PX4 inner loop on an airframe (:func:`px4_loop`)."""
    guarded = _numba.njit(nogil=True)(_make_guard(loop))

    def batch(x0, n_phys, ratio, dt, GK, vp, sp_tab, env_tab, noise, S, TAU, pk, A, P, fac, alpha, kdv, kdw,
              vpo, scale, period, delay_steps, cmd_delay, J, D, E):
        shared = noise.shape[0] == 1
        for i in _numba.prange(GK.shape[0]):
            nz = noise[0] if shared else noise[i]
            j, d, e = guarded(x0, n_phys, ratio, dt, GK[i], vp, sp_tab, env_tab, nz, S[i], TAU[i], pk, A, P, fac,
                              alpha, kdv, kdw, vpo, scale, period, delay_steps, cmd_delay)
            J[i], D[i], E[i] = j, d, e

    return _numba.njit(parallel=True, nogil=True)(batch)


_BATCH: dict[str, Callable[..., Any]] = {}


def _batch_loop(controller: str, px4: bool) -> Callable[..., Any]:
    key = f"px4:{controller}" if px4 else controller
    b = _BATCH.get(key)
    if b is None:
        b = _BATCH[key] = (_make_px4_batch(px4_loop(controller)) if px4
                           else _make_batch(controller_kernel(controller).loop))
    return b


def fly_batch(prep: PreparedFlight, controller: str, gains: Any, noise: NoiseSpec | None = None,
              seed: int | Any = 0, threads: int | None = None) -> list[FastResult | None]:
    """A batch of fast flights of one prepared flight, one per gain set, in one compiled call.

    The lanes fly in parallel (numba ``prange``, ``threads`` of them; None: numba's default,
    one per core), each through the loop :func:`fly` runs, so lane i is ``fly(prep, controller,
    gains[i], noise, seed)`` to the last bit. Without numba the flights are flown one by one.

    Parameters
    ----------
    prep, controller, noise
        As :func:`fly`.
    gains : sequence
        P gain dataclasses or packed tuples (all of one controller).
    seed : int or sequence of int
        One noise seed for every lane (the PSO's common random numbers) or one per lane.
    threads : int, optional
        numba threads for this call.

    Returns
    -------
    list of FastResult or None
        One per lane; None where the lane raised inside the kernel (:func:`fly` on it raises).
    """
    gks = [g if isinstance(g, tuple) else pack_gains(controller, g) for g in gains]
    seeds = [int(seed)] if np.ndim(seed) == 0 else [int(s) for s in seed]
    if len(seeds) not in (1, len(gks)):
        raise ValueError(f"fly_batch: expected one seed or {len(gks)}, got {len(seeds)}")
    kern = controller_kernel(controller)  # an unknown controller: ValueError, as fly
    if prep.px4 is not None:
        _px4_controller(controller)
    if _numba is None or not gks:
        out: list[FastResult | None] = []
        for i, gk in enumerate(gks):
            try:
                out.append(fly(prep, controller, gk, noise, seeds[0 if len(seeds) == 1 else i]))
            except (ArithmeticError, ValueError):
                out.append(None)
        return out
    P, n = len(gks), prep.n_ctrl
    GK = np.array(gks, dtype=float).reshape(P, -1)
    if noise is None:
        nz = np.zeros((1, 0, 12))
    else:
        nz = np.stack([noise_table(noise, n, prep.ratio * prep.dt, s) for s in seeds])  # as fly draws it
    S = np.empty((P, n, 12))
    TAU = np.empty((P, n, 4))
    J = np.zeros(P, dtype=np.int64)
    D = np.zeros(P, dtype=np.bool_)
    E = np.zeros(P, dtype=np.bool_)
    old = _numba.get_num_threads()
    if threads is not None:
        _numba.set_num_threads(batch_threads(threads))
    # one lane at a time to whichever thread is free: a diverged lane stops early, a static split would idle
    old_chunk = _numba.set_parallel_chunksize(1)
    try:
        if prep.px4 is not None:
            x = prep.px4
            _batch_loop(controller, True)(prep.x0, prep.n_phys, prep.ratio, prep.dt, GK, prep.vp, prep.sp_tab,
                                          prep.env_tab, nz, S, TAU, x.pk, x.alloc, x.alloc_pinv, x.thr_mdl_fac,
                                          x.motor_alpha, x.linear_drag, x.linear_rot_drag, x.vp_outer,
                                          x.thrust_scale, 1.0 / x.outer_rate, int(prep.outer_delay_steps),
                                          int(x.command_delay_steps), J, D, E)
        else:
            _batch_loop(controller, False)(prep.x0, prep.n_phys, prep.ratio, prep.dt, GK, prep.vp, prep.law_vp,
                                           prep.sp_tab, prep.env_tab, nz, kern.n_state, S, TAU,
                                           int(prep.outer_delay_steps), J, D, E)
    finally:
        _numba.set_num_threads(old)
        _numba.set_parallel_chunksize(old_chunk)
    out = []
    for i in range(P):
        if E[i]:
            out.append(None)
            continue
        j = int(J[i])
        out.append(FastResult(t=prep.t[:j].copy(), state=S[i, :j], tau=TAU[i, :j],
                              setpoint=prep.sp_tab[:j][:, [0, 1, 2, 9]], diverged=bool(D[i])))
    return out

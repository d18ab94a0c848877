"""The fast rollout with the sensor chain and the EKF: ``simulate(..., estimator="ekf")`` compiled.

The loop is :mod:`px4_smc.tuning.rollout`'s (plant at 1 kHz, controller kernel at the control
rate) with, after each physics step, what :class:`px4_smc.estimation.EstimationChain` does: the
Tables 1-2 sensors sampled as :class:`px4_smc.model.sensors.SensorSuite` samples them (its
schedules, its reading kernels :func:`~px4_smc.model.sensors.imu_reading`,
:func:`~px4_smc.model.sensors.mag_reading`, the GPS through :func:`~px4_smc.model.sensors.ned_to_geodetic`
and back, the accelerometer from eq. (1) with the ground's reaction) and the estimator's kernels
(:func:`~px4_smc.estimation.estimator.estimator_imu` per IMU sample); the controller sees the
estimator's output, as ``simulate`` gives it. The noise is the suite's: each sensor's stream of
``SeedSequence(seed).spawn(5)``, drawn before the flight in the suite's blocks.

Only the paper's structure (no PX4 airframe, no outer-loop delay) and an estimator started from
the true initial state (as ``simulate`` starts it). ``tests/test_ekf_rollout.py`` holds it to
:func:`px4_smc.simulate.simulate` with ``estimator="ekf"``.
"""

from __future__ import annotations

import math
import sys
from typing import Any, Callable

import numpy as np

from ..estimation import estimator as _est
from ..estimation.params import EstimatorParams
from ..model import dynamics as _dyn
from ..model import mixer as _mixer
from ..model import sensors as _sens
from ..params import Config
from ..sim import kernels as _kernels
from ..sim import step as _step
from . import rollout as _ro

__all__ = ["fly_ekf", "ekf_inputs"]

# sc, the sensors' constants: g, the field NED, noise stds (acc, gyro, mag, baro, gps pos, gps vel),
# bias walks (acc, gyro), initial biases (acc, gyro), periods (imu, baro), gps offset, period and
# delay, home (lat, lon, alt), 1 when the GPS is fused at its time of measurement
(C_G, C_M, C_SACC, C_SGYR, C_SMAG, C_SBARO, C_SGP, C_SGV, C_WACC, C_WGYR, C_BA, C_BG, C_PIMU, C_PBARO,
 C_GOFF, C_GPER, C_GDEL, C_HOME, C_DC) = 0, 1, 4, 5, 6, 7, 8, 9, 10, 11, 12, 15, 18, 19, 20, 21, 22, 23, 26
C_SIZE = 27
_BLOCK = 3 * 1024  # the suite's draw (px4_smc.model.sensors._Normals)


def _stream(rng: np.random.Generator, n: int) -> np.ndarray:
    """The first ``n`` (or more) numbers the suite's ``_Normals`` of ``rng`` hands out: its blocks,
    end to end (every take divides the block: nothing is skipped)."""
    return rng.standard_normal(_BLOCK * (n // _BLOCK + 1))


def ekf_inputs(prep: Any, cfg: Config, seed: int, params: EstimatorParams | None = None) -> dict:
    """The arrays of one flight with the sensors of ``cfg`` and noise seed ``seed`` (see the module docstring)."""
    sn, home = cfg.sensors, cfg.home
    on = 1.0 if cfg.simulation.noise else 0.0
    if on and not sn.isotropic:
        # the compiled sensor chain draws one std per sensor; flying another noise than asked is worse
        raise ValueError("sensors: the compiled EKF rollout takes isotropic noise only (*_noise_axes all 1); "
                         "fly per-axis noise (e.g. configs/px4_sensors/sih.yaml) with simulate or the fake vehicle")
    if sn.mag_rate > 0.0:
        raise ValueError("sensors: the compiled EKF rollout samples the magnetometer with every IMU sample "
                         "(mag_rate 0 only); fly another mag_rate with simulate or the fake vehicle")
    duration = prep.n_phys * prep.dt
    n_imu = int(duration * sn.imu_rate) + 2
    n_baro = int(duration * sn.baro_rate) + 2
    n_gps = int(duration / sn.gps_interval) + 2
    walk = on * max(sn.accel_bias_walk, sn.gyro_bias_walk) > 0.0
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(5)]
    per_imu_acc = (3 if walk else 0) + (3 if on * sn.accel_noise > 0.0 else 0)
    per_imu_gyr = (3 if walk else 0) + (3 if on * sn.gyro_noise > 0.0 else 0)
    NA = _stream(streams[0], 3 + n_imu * per_imu_acc)
    NG = _stream(streams[1], 3 + n_imu * per_imu_gyr)
    NM = _stream(streams[2], 3 * n_imu)
    NB = _stream(streams[3], n_baro)
    NP = _stream(streams[4], 6 * n_gps)
    sc = np.zeros(C_SIZE)
    sc[C_G] = home.gravity
    sc[C_M:C_M + 3] = cfg.magnetic_field.vector_ned()
    sc[C_SACC], sc[C_SGYR], sc[C_SMAG] = on * sn.accel_noise, on * sn.gyro_noise, on * sn.mag_noise
    sc[C_SBARO], sc[C_SGP], sc[C_SGV] = on * sn.baro_noise, on * sn.gps_pos_noise, on * sn.gps_vel_noise
    sc[C_WACC], sc[C_WGYR] = on * sn.accel_bias_walk, on * sn.gyro_bias_walk
    sc[C_BA:C_BA + 3] = [on * sn.accel_bias * n for n in NA[0:3].tolist()]
    sc[C_BG:C_BG + 3] = [on * sn.gyro_bias * n for n in NG[0:3].tolist()]
    sc[C_PIMU], sc[C_PBARO] = 1.0 / sn.imu_rate, 1.0 / sn.baro_rate
    sc[C_GOFF], sc[C_GPER], sc[C_GDEL] = sn.gps_start, sn.gps_interval, sn.gps_delay
    sc[C_HOME:C_HOME + 3] = home.lat, home.lon, home.alt
    est = _est.Estimator(sn, cfg.magnetic_field, home,
                         params if params is not None else EstimatorParams.from_sensors(sn), prep.x0)
    sc[C_DC] = 1.0 if est.params.delay_compensation else 0.0
    if est.params.output_tau_pos > 0.0:
        raise ValueError("estimator: the compiled EKF rollout has no output position filter (output_tau_pos 0 only)")
    # the rings cannot grow inside the loop: room for a horizon of samples and more
    h = est.horizon
    est._out.B = np.zeros((int(math.ceil(h * sn.imu_rate)) + 16, est._out.B.shape[1]))
    queues = [np.zeros((int(math.ceil(h * rate)) + 16, w))
              for rate, w in zip((sn.imu_rate, sn.baro_rate, 1.0 / sn.gps_interval), _est._QUEUE_WIDTH)]
    gps_pending = np.zeros((int(math.ceil(sn.gps_delay / sn.gps_interval)) + 8, 8))
    e, o = est._ekf, est._out
    return dict(sc=sc, NA=NA, NG=NG, NM=NM, NB=NB, NP=NP, x=e.x, P=e.P, k=e.k, B=o.B, O=o.O,
                MQ=queues[0], BQ=queues[1], GQ=queues[2], L=est._loop, GP=gps_pending)


_MAG, _BARO, _GPS = 2 * 0, 2 * 1, 2 * 2  # the queues' places in L (mag, baro, gps)


def _make_ekf_loop(ctrl: Callable[..., Any], src_key: str) -> Callable[..., Any]:
    """The loop of :func:`px4_smc.simulate.simulate` with ``estimator="ekf"`` around one controller kernel
    (``src_key``: the kernels' sources, in the closure so that numba's cache index changes with them)."""
    plant_step, has_diverged = _step.plant_step, _step.diverged
    mix, eq1 = _mixer._mixer_kernel, _dyn._eq1_kernel
    pmin, pmax = _dyn.VP_PMIN, _dyn.VP_PMAX
    limit = _step.DIVERGENCE_LIMIT
    tol = _sens.TIME_TOL
    adv, imu_reading, mag_reading, walk = (_sens.schedule_advance, _sens.imu_reading, _sens.mag_reading,
                                           _sens.bias_walk)
    to_geo, from_geo = _sens.ned_to_geodetic, _sens.geodetic_to_ned
    e2q = _ro.euler_to_quat
    start, imu_step, push = _est.estimator_start, _est.estimator_imu, _est.ring_push
    L_OUT, L_EULER, L_RATES = _est.L_OUT, _est.L_EULER, _est.L_RATES

    def loop(x0, n_phys, ratio, dt, gk, vp, vpl, sp_tab, env_tab, n_cstate, S, TAU,
             sc, NA, NG, NM, NB, NP, x, P, k, B, O, MQ, BQ, GQ, L, GP):
        src_key  # noqa: B018 - see the factory's docstring
        state = x0.copy()
        cs = np.zeros(n_cstate)
        motors = np.zeros(4)
        est = np.zeros(12)
        dt_ctrl = ratio * dt
        env_const = env_tab.shape[0] == 1
        g = sc[C_G]
        m_ned = (sc[C_M], sc[C_M + 1], sc[C_M + 2])
        ba = (sc[C_BA], sc[C_BA + 1], sc[C_BA + 2])
        bg = (sc[C_BG], sc[C_BG + 1], sc[C_BG + 2])
        ia, ig, im, ib, ip = 3, 3, 0, 0, 0  # the streams' positions (the biases took 3 each)
        k_imu, k_baro, k_gps = 0, 0, 0
        n_imu, n_baro, n_gps = 0.0, 0.0, sc[C_GOFF]
        gp_head, gp_n, gp_cap = 0, 0, GP.shape[0]
        t_imu_last = -1.0
        started = False
        nxt = 0.0
        j = 0
        diverged = False
        overflow = False
        for kk in range(n_phys):
            t = kk * dt
            if kk % ratio == 0:
                if started:  # Estimator.estimate(t): the output, its position carried to t
                    t_out = L[L_OUT]
                    for i in range(3):
                        v = L[L_OUT + 5 + i]
                        est[3 + i] = v
                        est[i] = L[L_OUT + 8 + i] + v * (t - t_out) if t > t_out else L[L_OUT + 8 + i]
                        est[6 + i] = L[L_EULER + i]
                        est[9 + i] = L[L_RATES + i]
                else:  # before the first IMU sample: the initial state
                    for i in range(12):
                        est[i] = x0[i]
                tau = ctrl(gk, vpl, cs, est, sp_tab[j], est, dt_ctrl)
                mv = mix(tau.thrust, tau.pitch, tau.roll, tau.yaw, vp[pmin], vp[pmax], True)
                motors[0], motors[1], motors[2], motors[3] = mv[0], mv[1], mv[2], mv[3]
                for i in range(12):
                    S[j, i] = state[i]
                TAU[j, 0], TAU[j, 1], TAU[j, 2], TAU[j, 3] = tau.thrust, tau.pitch, tau.roll, tau.yaw
                j += 1
            env = env_tab[0] if env_const else env_tab[kk]
            plant_step(state, motors, dt, vp, env)
            # EstimationChain.step(t + dt, ...): SensorSuite.update, then the estimator, in its order
            tc = t + dt
            if tc + tol >= nxt:
                imu_due = tc + tol >= n_imu
                if tc + tol >= n_gps:
                    gn, ge, gd, vn, ve, vd = state[0], state[1], state[2], state[3], state[4], state[5]
                    sp, sv = sc[C_SGP], sc[C_SGV]
                    if sp > 0.0 or sv > 0.0:
                        gn, ge, gd = gn + sp * NP[ip], ge + sp * NP[ip + 1], gd + sp * NP[ip + 2]
                        vn, ve, vd = vn + sv * NP[ip + 3], ve + sv * NP[ip + 4], vd + sv * NP[ip + 5]
                        ip += 6
                    lat, lon, alt = to_geo(gn, ge, gd, sc[C_HOME], sc[C_HOME + 1], sc[C_HOME + 2])
                    if gp_n >= gp_cap:
                        overflow = True
                        break
                    r = GP[(gp_head + gp_n) % gp_cap]
                    r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7] = tc, tc + sc[C_GDEL], lat, lon, alt, vn, ve, vd
                    gp_n += 1
                    k_gps = adv(sc[C_GOFF], sc[C_GPER], k_gps, tc)
                    n_gps = sc[C_GOFF] + k_gps * sc[C_GPER]
                while gp_n > 0 and tc + tol >= GP[gp_head, 1]:
                    r = GP[gp_head]
                    gp_head = (gp_head + 1) % gp_cap
                    gp_n -= 1
                    if started:
                        pos = from_geo(r[2], r[3], r[4], sc[C_HOME], sc[C_HOME + 1], sc[C_HOME + 2])
                        t_fuse = r[0] if sc[C_DC] != 0.0 else r[1]
                        if not push(GQ, L, _GPS, (t_fuse, pos[0], pos[1], pos[2], r[5], r[6], r[7])):
                            overflow = True
                if tc + tol >= n_baro:
                    h = -state[2]
                    if sc[C_SBARO] > 0.0:
                        h += sc[C_SBARO] * NB[ib]
                        ib += 1
                    if started and not push(BQ, L, _BARO, (tc, h)):
                        overflow = True
                    k_baro = adv(0.0, sc[C_PBARO], k_baro, tc)
                    n_baro = k_baro * sc[C_PBARO]
                if imu_due:
                    phi, theta, psi = state[6], state[7], state[8]
                    nm = (0.0, 0.0, 0.0)
                    if sc[C_SMAG] > 0.0:
                        nm = (NM[im], NM[im + 1], NM[im + 2])
                        im += 3
                    m = mag_reading(phi, theta, psi, m_ned, sc[C_SMAG], nm)
                    if started and not push(MQ, L, _MAG, (tc, m[0], m[1], m[2])):
                        overflow = True
                    d = eq1(state, motors, vp, env)
                    a_n, a_e, a_d = d[3], d[4], d[5]
                    if state[2] >= -1e-6 and a_d > 0.0 and state[5] >= 0.0:  # resting on the ground
                        a_n, a_e, a_d = 0.0, 0.0, 0.0
                    if t_imu_last >= 0.0 and (sc[C_WACC] > 0.0 or sc[C_WGYR] > 0.0):
                        dti = max(tc - t_imu_last, 0.0)
                        ba = walk(ba, sc[C_WACC] * math.sqrt(dti), (NA[ia], NA[ia + 1], NA[ia + 2]))
                        bg = walk(bg, sc[C_WGYR] * math.sqrt(dti), (NG[ig], NG[ig + 1], NG[ig + 2]))
                        ia += 3
                        ig += 3
                    t_imu_last = tc
                    na = (0.0, 0.0, 0.0)
                    ng = (0.0, 0.0, 0.0)
                    if sc[C_SACC] > 0.0:
                        na = (NA[ia], NA[ia + 1], NA[ia + 2])
                        ia += 3
                    if sc[C_SGYR] > 0.0:
                        ng = (NG[ig], NG[ig + 1], NG[ig + 2])
                        ig += 3
                    f, w = imu_reading(phi, theta, psi, (a_n, a_e, a_d), (state[9], state[10], state[11]), g,
                                       sc[C_SACC], sc[C_SGYR], na, ng, ba, bg)
                    if not started:
                        q = e2q(x0[6], x0[7], x0[8])
                        start(x, P, k, B, O, L, tc, (q[0], q[1], q[2], q[3]), (x0[3], x0[4], x0[5]),
                              (x0[0], x0[1], x0[2]), w, f)
                        started = True
                    elif not imu_step(x, P, k, B, O, MQ, BQ, GQ, L, tc, w, f):
                        overflow = True
                    k_imu = adv(0.0, sc[C_PIMU], k_imu, tc)
                    n_imu = k_imu * sc[C_PIMU]
                nxt = min(n_imu, n_baro, n_gps)
                if gp_n > 0:
                    nxt = min(nxt, GP[gp_head, 1])
                if overflow:
                    break
            if has_diverged(state, limit):
                diverged = True
                break
        return j, diverged, overflow

    return loop


_LOOPS: dict[str, Callable[..., Any]] = {}


def ekf_loop(controller: str) -> Callable[..., Any]:
    """The loop for ``controller``, compiled (once per process; kept on disk, keyed on the sources of every
    module whose kernels it reaches: :func:`px4_smc.sim.kernels.entry`)."""
    f = _LOOPS.get(controller)
    if f is None:
        _ro.controller_kernel(controller)  # registers the law's kernels
        ctrl = _ro.CONTROLLER_KERNELS[controller][0]
        from ..estimation import ekf, estimator, output

        f = _LOOPS[controller] = _kernels.entry(lambda key: _make_ekf_loop(ctrl, key), ekf, estimator, output,
                                                _sens, _ro, sys.modules[__name__])
    return f


def fly_ekf(prep: Any, controller: str, gains: Any, cfg: Config, seed: int,
            params: EstimatorParams | None = None) -> Any:
    """One fast flight on the estimator's output: :func:`px4_smc.simulate.simulate` with ``estimator="ekf"``.

    Parameters
    ----------
    prep : PreparedFlight
        From :func:`px4_smc.tuning.rollout.prepare_flight` (no airframe, no outer delay).
    controller : str
        A key of :data:`px4_smc.tuning.rollout.CONTROLLER_KERNELS`.
    gains : dataclass or tuple
        The controller's gains or its packed tuple.
    cfg : Config
        Tables 1, 2, 4 (sensors, field, home) and ``simulation.noise``; the plant of ``prep``.
    seed : int
        The sensor noise seed (``simulate``'s ``seed``).
    params : EstimatorParams, optional
        Default ``EstimatorParams.from_sensors(cfg.sensors)``.

    Returns
    -------
    FastResult
    """
    if prep.px4 is not None or prep.outer_delay_steps:
        raise ValueError("fast rollout with the EKF: the paper's structure only (no airframe, no outer delay)")
    loop = ekf_loop(controller)
    kern = _ro.controller_kernel(controller)
    gk = gains if isinstance(gains, tuple) else _ro.pack_gains(controller, gains)
    a = ekf_inputs(prep, cfg, seed, params)
    n = prep.n_ctrl
    S, TAU = np.empty((n, 12)), np.empty((n, 4))
    j, diverged, overflow = loop(prep.x0, prep.n_phys, prep.ratio, prep.dt, gk, prep.vp, prep.law_vp, prep.sp_tab,
                                 prep.env_tab, kern.n_state, S, TAU, a["sc"], a["NA"], a["NG"], a["NM"], a["NB"],
                                 a["NP"], a["x"], a["P"], a["k"], a["B"], a["O"], a["MQ"], a["BQ"], a["GQ"],
                                 a["L"], a["GP"])
    if overflow:
        raise RuntimeError("fast rollout with the EKF: a sample ring overflowed (a bug)")
    sp = prep.sp_tab[:j][:, [0, 1, 2, 9]]
    return _ro.FastResult(t=prep.t[:j].copy(), state=S[:j], tau=TAU[:j], setpoint=sp, diverged=bool(diverged))

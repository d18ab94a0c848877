"""The estimator between the sensors and the controller (issue 3).

The manoeuvre tests fly the plant with a small PD position / attitude loop
written here (a test helper, not a product controller), once on the truth and
once on the estimate, with and without delay compensation.
"""

import dataclasses
import math

import numpy as np
import pytest

from px4_smc.estimate import StateEstimate, estimate_from_state
from px4_smc.estimation import Estimator, EstimatorParams, OutputPredictor, initial_attitude, strapdown
from px4_smc.frames import wrap_pi
from px4_smc.model.dynamics import initial_state, rk4_step, state_derivative
from px4_smc.model.sensors import ImuSample, SensorSuite

DT = 1e-3


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


def hover_errors(cfg, seconds=60.0, seed=11, state=None, estimator=None, **est_kw):
    """Run sensors + estimator on a vehicle hovering still; errors at 250 Hz."""
    s = initial_state(yaw=0.3) if state is None else state
    sd = np.zeros(12)  # at rest: zero acceleration
    suite = SensorSuite.from_config(cfg, seed=seed)
    est = estimator or Estimator.from_config(cfg, **est_kw)
    rows = []
    for i in range(int(round(seconds / DT))):
        for smp in suite.update(i * DT, s, sd):
            est.update(smp)
        if i % 4 == 0:
            e = est.estimate()
            rows.append(np.r_[e.position - s[0:3], e.euler[0:2] - s[6:8], wrap_pi(e.euler[2] - s[8])])
    return np.array(rows), est


class PD:
    """Test helper: PD position loop -> tilt and thrust, PD attitude loop -> torques -> motors."""

    def __init__(self, vehicle, g):
        self.vp, self.g = vehicle, g
        arm = math.sqrt(2.0) / 2.0 * vehicle.arm_length
        k = vehicle.Q_max / vehicle.T_max
        # [thrust, L, M, N] of the motor thrusts T_1..T_4 (see mixer.forces_from_motors)
        A = np.array([[1, 1, 1, 1], [-arm, arm, arm, -arm], [arm, -arm, arm, -arm], [k, k, -k, -k]])
        self.Ainv = np.linalg.inv(A)

    def __call__(self, se, ref):
        vp, g = self.vp, self.g
        a = 2.0 * (ref - se.position) - 2.8 * se.velocity
        ah = math.hypot(a[0], a[1])
        if ah > 4.0:
            a[0:2] *= 4.0 / ah
        phi, th, psi = se.euler
        af = a[0] * math.cos(psi) + a[1] * math.sin(psi)
        ar = -a[0] * math.sin(psi) + a[1] * math.cos(psi)
        gz = g - a[2]
        th_d = math.atan2(-af, gz)
        ph_d = math.atan2(ar * math.cos(th_d), gz)
        thrust = vp.mass * gz / (math.cos(phi) * math.cos(th))
        w = 15.0
        kp, kd = w * w, 1.6 * w
        p, q, r = se.rates
        torques = (vp.Jx * (kp * (ph_d - phi) - kd * p), vp.Jy * (kp * (th_d - th) - kd * q),
                   vp.Jz * (kp * wrap_pi(-psi) - kd * r))
        return np.clip(self.Ainv @ np.array([thrust, *torques]) / vp.T_max, 0.0, 1.0)


def fly_step(cfg, on="estimate", compensate=True, seconds=10.0, seed=3, step=4.0):
    """A 4 m north step at t = 1 s from hover at home; returns per-250 Hz rows of
    (t, true position, estimated position)."""
    vp, g = cfg.vehicle, cfg.home.gravity
    ctrl = PD(vp, g)
    suite = SensorSuite.from_config(cfg, seed=seed)
    est = Estimator.from_config(cfg, delay_compensation=compensate)
    s = initial_state()
    motors = ctrl(estimate_from_state(0.0, s), np.zeros(3))
    rows = []
    for i in range(int(round(seconds / DT))):
        t = i * DT
        for smp in suite.update(t, s, lambda: state_derivative(s, motors, vp, g)):
            est.update(smp)
        if i % 4 == 0:  # the controller at the IMU rate, on the newest estimate
            se = est.estimate()
            ref = np.array([step if t >= 1.0 else 0.0, 0.0, 0.0])
            motors = ctrl(se if on == "estimate" else estimate_from_state(t, s), ref)
            rows.append(np.r_[t, s[0:3], se.position])
        s = rk4_step(s, motors, DT, vp, g)
    return np.array(rows)


@pytest.fixture(scope="module")
def step_runs(cfg):
    return {
        "truth": fly_step(cfg, on="truth"),
        "ekf": fly_step(cfg, on="estimate", compensate=True),
        "no_delay_comp": fly_step(cfg, on="estimate", compensate=False),
    }


def position_error(rows):
    return np.linalg.norm(rows[:, 4:7] - rows[:, 1:4], axis=1)


# --------------------------------------------------------------------------------------
# hover
# --------------------------------------------------------------------------------------


def test_hover_60s_with_table1_noise(cfg):
    err, est = hover_errors(cfg, seconds=60.0)
    pos_rms = math.sqrt(np.mean(np.sum(err[:, 0:3] ** 2, axis=1)))
    roll_rms, pitch_rms, yaw_rms = np.degrees(np.sqrt(np.mean(err[:, 3:6] ** 2, axis=0)))
    tilt_rms = math.hypot(roll_rms, pitch_rms)
    report = f"pos {pos_rms:.4f} m, roll {roll_rms:.3f}, pitch {pitch_rms:.3f}, yaw {yaw_rms:.3f} deg"
    assert pos_rms <= 0.05, report
    assert tilt_rms <= 0.5, report
    assert yaw_rms <= 1.0, report
    # what we reach (issue 3 asks for 0.05 m, 0.5 deg, 1 deg): about 0.012 m, 0.07 deg, 0.09 deg
    assert pos_rms < 0.03 and tilt_rms < 0.2 and yaw_rms < 0.3, report
    assert est.fused["gps"] > 1000 and est.fused["baro"] > 2900 and est.fused["mag"] > 14000
    assert est.dropped == 0


def test_hover_estimates_a_gyro_and_accel_bias(cfg):
    sp = dataclasses.replace(cfg.sensors, gyro_bias=0.02, accel_bias=0.2)
    c = dataclasses.replace(cfg, sensors=sp)
    suite_bias = SensorSuite.from_config(c, seed=11)  # same seed as hover_errors: same biases
    err, est = hover_errors(c, seconds=30.0)
    bg, ba = est.biases
    assert np.allclose(bg, suite_bias.gyro_bias, atol=1e-3)
    assert abs(ba[2] - suite_bias.accel_bias[2]) < 0.01  # z: observed by baro and GPS height
    assert np.sqrt(np.mean(np.sum(err[-2500:, 0:3] ** 2, axis=1))) < 0.05
    # In a still hover a horizontal accelerometer bias cannot be told from a tilt about the
    # magnetic field's direction (the field pins the other two axes); the tilt error that
    # remains is about bias / g = 1.2 deg here. A gyro bias alone is fully removed:
    c = dataclasses.replace(cfg, sensors=dataclasses.replace(cfg.sensors, gyro_bias=0.02))
    err, est = hover_errors(c, seconds=30.0)
    assert np.degrees(np.sqrt(np.mean(err[-2500:, 3:6] ** 2, axis=0))).max() < 0.3


# --------------------------------------------------------------------------------------
# the 4 m step, with and without delay compensation
# --------------------------------------------------------------------------------------


def test_step_estimate_error_below_0p2m_throughout(step_runs):
    rows = step_runs["ekf"]
    err = position_error(rows)
    assert err.max() < 0.2, f"max {err.max():.3f} m"
    assert err.max() < 0.08  # we reach about 0.04 m
    # the vehicle flown on the estimate follows the one flown on the truth
    truth = step_runs["truth"]
    assert np.abs(rows[:, 1:4] - truth[:, 1:4]).max() < 0.1
    assert rows[-1, 1] == pytest.approx(4.0, abs=0.05)


def test_without_delay_compensation_the_error_is_larger_and_the_loop_oscillates(step_runs):
    good, bad = step_runs["ekf"], step_runs["no_delay_comp"]
    e_good, e_bad = position_error(good), position_error(bad)
    assert e_bad.max() > 0.4                       # about 1 m: the 300 ms old fix taken as current
    assert e_bad.max() > 5.0 * e_good.max()
    assert np.sqrt(np.mean(e_bad ** 2)) > 5.0 * np.sqrt(np.mean(e_good ** 2))
    # the loop closed on it overshoots the 4 m step and swings back under it (about +0.54 m,
    # then -0.8 m); on the compensated estimate it does neither
    for rows, big in ((bad, True), (good, False)):
        x = rows[:, 1]
        peak = int(np.argmax(x))
        over, under = x[peak] - 4.0, 4.0 - x[peak:].min()
        if big:
            assert over > 0.3 and under > 0.3, (over, under)
        else:
            assert over < 0.05 and under < 0.05, (over, under)


# --------------------------------------------------------------------------------------
# parts
# --------------------------------------------------------------------------------------


def test_output_predictor_equals_repropagating_the_horizon_state():
    """The closed form of the output equals stepping the strapdown from the EKF state
    at the horizon through the buffered samples, also across an origin re-base."""
    g = 9.81
    rng = np.random.default_rng(0)
    op = OutputPredictor(g)
    samples = [ImuSample(0.0, (0.0, 0.0, -g), (0.0, 0.0, 0.0))]
    for k in range(1, 400):
        samples.append(ImuSample(0.4 * k, tuple(rng.normal(0, 2, 3) + (0, 0, -g)), tuple(rng.normal(0, 0.5, 3))))
    op.reset(0.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), samples[0])
    bg, ba = (0.01, -0.02, 0.005), (0.1, 0.0, -0.05)
    anchor_i = 0
    for k in range(1, len(samples)):
        op.push(samples[k], bg, ba)
        if k % 7 == 0:  # the EKF catches up 5 samples and lands somewhere else
            for _ in range(5):
                op.pop()
                anchor_i += 1
            q = np.r_[1.0, rng.normal(0, 0.1, 3)]
            q = tuple(q / np.linalg.norm(q))
            va, pa = tuple(rng.normal(0, 1, 3)), tuple(rng.normal(0, 10, 3))
            op.anchor(q, va, pa)
            anchor = (q, va, pa)
        if k % 7 == 3 and anchor_i > 0:
            q, v, p = anchor
            for j in range(anchor_i + 1, k + 1):
                a, b = samples[j - 1], samples[j]
                q, v, p, _, _ = strapdown(q, v, p, np.subtract(a.gyro, bg), np.subtract(b.gyro, bg),
                                          np.subtract(a.accel, ba), np.subtract(b.accel, ba), b.t - a.t, g)
            t, qn, vn, pn = op.newest()
            assert t == samples[k].t
            assert np.allclose(qn, q, atol=1e-9) or np.allclose(qn, -np.array(q), atol=1e-9)
            assert np.allclose(vn, v, atol=1e-7) and np.allclose(pn, p, atol=1e-6)
    assert samples[-1].t > 2 * 60.0  # the origin was moved at least twice


def test_initial_attitude_from_accelerometer_and_magnetometer(cfg):
    for euler in ((0.1, -0.2, 2.5), (-0.3, 0.25, -1.0), (0.0, 0.0, math.pi / 2)):
        s = initial_state()
        s[6:9] = euler
        suite = SensorSuite.from_config(cfg, noise=False)
        *_, mag, imu = suite.update(0.0, s, np.zeros(12))
        got = initial_attitude(imu.accel, mag.field, cfg.magnetic_field.vector_ned())
        assert np.allclose(got, euler, atol=1e-9)


def test_starts_from_the_first_samples_or_a_known_state(cfg):
    # from the samples: level at rest at INIT-N/E/D, heading from the magnetometer
    err, est = hover_errors(cfg, seconds=2.0, state=initial_state(yaw=-2.0))
    assert abs(math.degrees(err[0, 5])) < 2.0 and np.max(np.abs(err[:, 0:3])) < 0.1
    # from a known state, anywhere
    s = initial_state((5.0, -3.0, -12.0), yaw=1.2)
    est = Estimator.from_config(cfg, initial_state=s)
    err, _ = hover_errors(cfg, seconds=2.0, state=s, estimator=est)
    assert np.all(err[0] == 0.0)
    assert np.max(np.abs(err[:, 0:3])) < 0.05 and np.max(np.abs(err[:, 3:6])) < math.radians(1.0)


def test_estimate_is_a_state_estimate_at_the_newest_imu_time(cfg):
    suite = SensorSuite.from_config(cfg, seed=1)
    est = Estimator.from_config(cfg)
    with pytest.raises(RuntimeError):
        est.estimate()
    for i in range(10):
        est.update_many(suite.update(i * DT, initial_state(), np.zeros(12)))
    e = est.estimate()
    assert isinstance(e, StateEstimate) and e.is_finite()
    assert e.t == pytest.approx(0.008)
    assert est.estimate(0.0095).t == pytest.approx(0.0095)
    assert est.horizon == pytest.approx(0.3)
    assert Estimator.from_config(cfg, delay_compensation=False).horizon == 0.0
    with pytest.raises(TypeError):
        est.update("not a sample")


def test_deterministic(cfg):
    a, _ = hover_errors(cfg, seconds=1.0, seed=4)
    b, _ = hover_errors(cfg, seconds=1.0, seed=4)
    assert np.array_equal(a, b)


def test_params_from_table1(cfg):
    p = EstimatorParams.from_sensors(cfg.sensors)
    assert (p.accel_noise, p.gyro_noise, p.mag_noise, p.baro_noise) == (0.05, 0.01, 0.005, 0.1)
    assert p.gps_pos_noise > 0.0 and p.gps_vel_noise > 0.0  # Table 1 has none: floors
    assert EstimatorParams.from_sensors(cfg.sensors, delay_compensation=False).delay_compensation is False


def test_chain_on_the_ground_and_in_the_loops_interface(cfg, vehicle, g):
    """make_estimation_chain is what simulate() and the fake vehicle step after each physics
    step; on the ground with the motors off the accelerometer reads the ground's reaction."""
    from px4_smc.estimation import make_estimation_chain
    from px4_smc.model.ground import apply_ground

    s = initial_state()
    chain = make_estimation_chain(cfg, seed=2, initial_state=s)
    assert chain.estimate(0.0).t == 0.0 and np.all(chain.estimate(0.0).position == 0.0)  # before any sample
    motors = np.zeros(4)
    for k in range(3000):
        new = apply_ground(rk4_step(s, motors, DT, vehicle, g))
        chain.step((k + 1) * DT, s, new, motors, (np.zeros(3), np.zeros(3), np.zeros(3)))
        s = new
    imu = chain.latest["imu"]
    assert imu.accel[2] == pytest.approx(-g, abs=0.3)  # not free fall (0)
    e = chain.estimate(3.0)
    assert np.max(np.abs(e.position)) < 0.05 and np.max(np.abs(e.velocity)) < 0.05
    assert set(chain.latest) == {"imu", "mag", "baro", "gps"}


class _ScriptedEstimator:
    """Stands in for the Estimator: reports the position / velocity a test scripts."""

    initialised = True

    def __init__(self):
        self.t, self.p, self.v = 0.0, np.zeros(3), np.zeros(3)

    def estimate(self, t=None):
        return StateEstimate(t=self.t, position=self.p.copy(), velocity=self.v.copy(), euler=np.zeros(3),
                             rates=np.zeros(3))


def test_output_position_filter_passes_a_consistent_pair_and_spreads_a_correction_over_tau(cfg):
    """output_tau_pos (EKF2_TAU_POS): the reported position integrates the velocity and is pulled to the
    filter's position; a 0.1 m fix correction reaches it as 0.1 (1 - exp(-t / tau))."""
    from px4_smc.estimation import make_estimation_chain

    tau, dt = 0.25, 0.004
    chain = make_estimation_chain(cfg, seed=0, output_tau_pos=tau)
    chain.estimator = src = _ScriptedEstimator()
    v = np.array([1.0, -2.0, 0.5])
    src.v = v
    for k in range(250):  # 1 s at constant velocity: the filter's position is the integral of v
        src.t, src.p = k * dt, v * k * dt
        chain._filter_position()
    assert np.allclose(chain.estimate(src.t).position, src.p, atol=1e-9)
    jump = np.array([0.1, 0.0, -0.1])
    t0 = src.t
    for k in range(1, 63):  # the filter's position jumps by 0.1 m (a GPS correction), then 0.248 s
        src.t = t0 + k * dt
        src.p = v * src.t + jump
        chain._filter_position()
        out = chain.estimate(src.t).position
    gone = 1.0 - math.exp(-(src.t - t0) / tau)
    assert np.allclose(out - v * src.t, jump * gone, atol=1e-9)
    assert 0.6 < gone < 0.65  # about one time constant
    # off (the default): the filter's position as it is
    assert EstimatorParams().output_tau_pos == 0.0


def test_gps_height_has_its_own_variance():
    """``gps_hgt_noise`` (EKF2's GNSS height: max(epv, 1.5 EKF2_GPS_P_NOISE)): one fix on a fresh filter of
    position variance s0^2 leaves s0^2 R / (s0^2 + R) per axis, R the axis' own (0.9^2 north and east, 1.78^2
    down); with the figure 0 all three take the horizontal one."""
    from px4_smc.estimation.ekf import E_P, ErrorStateEkf

    s0 = 2.0
    for hgt, want_down in ((1.78, 1.78), (0.0, 0.9)):
        p = EstimatorParams(gps_pos_noise=0.9, gps_hgt_noise=hgt, init_pos_std=s0)
        ekf = ErrorStateEkf(p, 9.81, (0.2, 0.0, 0.4))
        ekf.reset(0.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, -9.81))
        ekf.fuse_gps((0.3, -0.2, 0.1), (0.0, 0.0, 0.0), 0.0)
        var = np.diag(ekf.P)[E_P:E_P + 3]
        for v, r in zip(var, (0.9, 0.9, want_down)):
            assert v == pytest.approx(s0 ** 2 * r ** 2 / (s0 ** 2 + r ** 2), rel=1e-9)


def test_ekf2_output_passes_a_consistent_estimate_and_spreads_a_correction_as_ekf2():
    """EKF2's output predictor (px4_smc.estimation.chain.Ekf2Output): an estimate that is the integral of the
    IMU passes unchanged; a 0.5 m/s jump of the filter's velocity reaches the output as EKF2's PD+I shapes
    it (output_predictor.cpp: "a PD feedback tuned to a 5% overshoot"), about 63 % in tau."""
    from px4_smc.estimation.chain import Ekf2Output

    g, dt, tau = 9.81, 0.004, 0.25
    out = Ekf2Output(tau, tau, g)
    accel = (0.5, -0.2, 0.0)  # NED, constant: level, specific force (a_n, a_e, -g)
    imu_f = (accel[0], accel[1], accel[2] - g)
    jump_at, jump = 2.0, 0.5
    errs = []
    for k in range(1500):
        t = k * dt
        v = np.array(accel) * t + (jump if t >= jump_at else 0.0) * np.array([1.0, 0.0, 0.0])
        p = 0.5 * np.array(accel) * t * t + np.array([1.0, 0.0, 0.0]) * jump * max(t - jump_at, 0.0)
        est = StateEstimate(t=t, position=p, velocity=v, euler=np.zeros(3), rates=np.zeros(3))
        out.imu(ImuSample(t, imu_f, (0.0, 0.0, 0.0)), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), est)
        if t < jump_at:
            assert np.allclose(out.v, v, atol=1e-9) and np.allclose(out.p, p, atol=1e-9)
        else:
            errs.append((t - jump_at, (v[0] - out.v[0]) / jump))
    e = np.array(errs)
    t63 = e[np.argmax(e[:, 1] <= 1.0 - 0.632), 0]
    assert 0.18 <= t63 <= 0.30, t63
    overshoot = -e[:, 1].min()
    assert 0.01 <= overshoot <= 0.10, overshoot
    # the integral's slow mode (about 1 - g / 10 per update, a time constant near 2.5 s) then returns it
    late = e[e[:, 0] >= 3.0, 1]
    assert np.all(np.abs(late) < overshoot) and abs(late[-1]) < abs(late[0])

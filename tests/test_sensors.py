"""The sensors of Tables 1-2: noise, timing, frames and units."""

import dataclasses
import math

import numpy as np
import pytest

from px4_smc.frames import rotation_matrix
from px4_smc.model.dynamics import initial_state, state_derivative
from px4_smc.model.mixer import hover_tau_thrust, motors_from_virtual
from px4_smc.model.sensors import (
    EARTH_RADIUS,
    BaroSample,
    GpsSample,
    ImuSample,
    MagSample,
    SensorSuite,
    altitude_from_pressure,
    geodetic_to_ned,
    ned_to_geodetic,
    pressure_from_altitude,
    specific_force_body,
)

N = 100_000


def collect(suite, times, state, state_dot):
    """Run the suite at the given call times; samples by type."""
    out = {ImuSample: [], MagSample: [], BaroSample: [], GpsSample: []}
    for t in times:
        for s in suite.update(float(t), state, state_dot):
            out[type(s)].append(s)
    return out


@pytest.fixture(scope="module")
def noise_run(cfg):
    """1e5 samples of every sensor: all rates set to the IMU's (250 Hz) for the test,
    GPS noise switched on (Table 1 has none), a tilted, accelerating, rotating truth."""
    sp = dataclasses.replace(cfg.sensors, baro_rate=250.0, gps_interval=0.004, gps_start=0.0,
                             gps_pos_noise=0.5, gps_vel_noise=0.2)
    suite = SensorSuite(sp, cfg.magnetic_field, cfg.home, seed=7)
    state = initial_state((10.0, -5.0, -20.0), yaw=1.0)
    state[3:6] = (1.0, -2.0, 0.5)
    state[6:9] = (0.1, -0.2, 1.0)
    state[9:12] = (0.3, -0.1, 0.2)
    sd = np.zeros(12)
    sd[3:6] = (0.5, -1.0, 2.0)
    dt = 1.0 / sp.imu_rate
    times = np.arange(N + int(round(sp.gps_delay / dt)) + 1) * dt
    return sp, state, sd, collect(suite, times, state, sd)


def test_imu_noise_std_and_mean_match_table1(cfg, noise_run):
    sp, state, sd, out = noise_run
    imu = out[ImuSample][:N]
    assert len(imu) == N
    acc = np.array([s.accel for s in imu])
    gyr = np.array([s.gyro for s in imu])
    f_true = np.array(specific_force_body(state[6:9], sd[3:6], cfg.home.gravity))
    for err, std in ((acc - f_true, sp.accel_noise), (gyr - state[9:12], sp.gyro_noise)):
        assert np.allclose(err.std(axis=0), std, rtol=0.03)
        assert np.all(np.abs(err.mean(axis=0)) < 4 * std / math.sqrt(N))  # unbiased
    assert sp.accel_noise == 0.05 and sp.gyro_noise == 0.01  # Table 1


def test_mag_noise_std_and_mean_match_table1(cfg, noise_run):
    sp, state, _, out = noise_run
    mag = np.array([s.field for s in out[MagSample][:N]])
    R = rotation_matrix(*state[6:9])
    err = mag - R.T @ np.array(cfg.magnetic_field.vector_ned())
    assert np.allclose(err.std(axis=0), sp.mag_noise, rtol=0.03)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * sp.mag_noise / math.sqrt(N))
    assert sp.mag_noise == 0.005


def test_baro_noise_std_and_mean_match_table1(cfg, noise_run):
    sp, state, _, out = noise_run
    baro = out[BaroSample][:N]
    alt = np.array([s.altitude for s in baro])
    err = alt - (-state[2])
    assert err.std() == pytest.approx(sp.baro_noise, rel=0.03)
    assert abs(err.mean()) < 4 * sp.baro_noise / math.sqrt(N)
    assert sp.baro_noise == 0.1
    # the pressure is the standard atmosphere at home altitude + the (noisy) altitude
    for s in baro[:100]:
        assert altitude_from_pressure(s.pressure) - cfg.home.alt == pytest.approx(s.altitude, abs=1e-6)


def test_gps_noise_std_and_mean(cfg, noise_run):
    sp, state, _, out = noise_run
    gps = out[GpsSample][:N]
    assert len(gps) == N
    h = cfg.home
    pos = np.array([geodetic_to_ned(s.lat, s.lon, s.alt, h.lat, h.lon, h.alt) for s in gps])
    vel = np.array([s.vel_ned for s in gps])
    for err, std in ((pos - state[0:3], sp.gps_pos_noise), (vel - state[3:6], sp.gps_vel_noise)):
        assert np.allclose(err.std(axis=0), std, rtol=0.03)
        assert np.all(np.abs(err.mean(axis=0)) < 4 * std / math.sqrt(N))


def test_table1_has_no_gps_noise_so_fixes_are_exact(cfg):
    suite = SensorSuite.from_config(cfg, seed=1)
    state = initial_state((3.0, 4.0, -5.0))
    out = collect(suite, np.arange(1000) * 1e-3, state, np.zeros(12))
    h = cfg.home
    for s in out[GpsSample]:
        assert np.allclose(geodetic_to_ned(s.lat, s.lon, s.alt, h.lat, h.lon, h.alt), state[0:3], atol=1e-6)


def test_gps_arrives_every_50ms_with_the_position_of_300ms_earlier(cfg):
    """Measured on a moving truth: each fix is compared with the trajectory."""
    sp = cfg.sensors
    assert (sp.gps_interval, sp.gps_delay, sp.gps_start) == (0.050, 0.300, 0.010)  # Table 1
    suite = SensorSuite.from_config(cfg, seed=2)
    p0, vel = np.array([1.0, 2.0, -3.0]), np.array([2.0, -1.5, -0.5])
    h = cfg.home
    arrivals, fixes = [], []
    for i in range(3000):
        t = i * 1e-3
        state = initial_state(p0 + vel * t)
        state[3:6] = vel
        for s in suite.update(t, state, np.zeros(12)):
            if isinstance(s, GpsSample):
                arrivals.append(t)
                fixes.append(s)
    arrivals = np.array(arrivals)
    assert arrivals[0] == pytest.approx(sp.gps_start + sp.gps_delay, abs=1e-9)
    assert np.allclose(np.diff(arrivals), sp.gps_interval, atol=1e-9)
    pos = np.array([geodetic_to_ned(s.lat, s.lon, s.alt, h.lat, h.lon, h.alt) for s in fixes])
    # the lag that best explains the positions on the known trajectory (least squares)
    lag = np.sum((arrivals[:, None] * vel - (pos - p0)) * vel) / (len(pos) * vel @ vel)
    assert lag == pytest.approx(0.300, abs=1e-6)
    assert np.allclose([s.t_arrival - s.t for s in fixes], 0.300)
    assert np.allclose([s.t for s in fixes], arrivals - 0.300, atol=1e-9)
    assert np.allclose([s.vel_ned for s in fixes], vel)


def test_gps_units_for_mavlink(cfg):
    h = cfg.home
    s = GpsSample(0.0, 0.3, h.lat, h.lon, h.alt, (3.0, 4.0, -1.0))
    assert (s.lat_e7, s.lon_e7, s.alt_mm) == (557533950, 376254270, 155000)
    assert s.ground_speed_cm_s == 500
    assert s.vel_ned_cm_s == (300, 400, -100)
    assert s.course_cdeg == int(round(math.degrees(math.atan2(4.0, 3.0)) * 100))
    assert isinstance(s.lat_e7, int)


def test_map_projection_is_azimuthal_equidistant_about_home(cfg):
    h = cfg.home
    lat, lon, alt = ned_to_geodetic(1000.0, 0.0, -20.0, h.lat, h.lon, h.alt)
    assert lat - h.lat == pytest.approx(math.degrees(1000.0 / EARTH_RADIUS), rel=1e-12)
    assert lon == pytest.approx(h.lon, abs=1e-12)
    assert alt == pytest.approx(175.0)
    # 1 km east: the great-circle distance from home is 1 km
    lat, lon, _ = ned_to_geodetic(0.0, 1000.0, 0.0, h.lat, h.lon, h.alt)
    la0, la1, dlo = math.radians(h.lat), math.radians(lat), math.radians(lon - h.lon)
    hav = math.sin((la1 - la0) / 2) ** 2 + math.cos(la0) * math.cos(la1) * math.sin(dlo / 2) ** 2
    d = 2.0 * EARTH_RADIUS * math.asin(math.sqrt(hav))  # haversine
    assert d == pytest.approx(1000.0, rel=1e-9)
    rng = np.random.default_rng(0)
    for n, e, dd in rng.uniform(-5000, 5000, size=(50, 3)):
        back = geodetic_to_ned(*ned_to_geodetic(n, e, dd, h.lat, h.lon, h.alt), h.lat, h.lon, h.alt)
        assert np.allclose(back, (n, e, dd), atol=1e-6)


def test_mag_reads_table2_level_and_rotates_with_yaw(cfg):
    mf = cfg.magnetic_field
    suite = SensorSuite.from_config(cfg, noise=False)
    level = collect(suite, [0.0], initial_state(), np.zeros(12))[MagSample][0].field
    assert np.allclose(level, (0.4487, 0.01669, 0.89353), atol=1e-12)  # Table 2 N, E, D
    assert math.degrees(math.atan2(level[1], level[0])) == pytest.approx(mf.declination, abs=0.01)
    # Table 2 prints Incl = 63.33588 deg; its own N/E/D give 63.320 deg (the code uses N/E/D)
    assert math.degrees(math.atan2(level[2], math.hypot(level[0], level[1]))) == pytest.approx(
        mf.inclination, abs=0.02)
    assert np.linalg.norm(level) == pytest.approx(mf.total_intensity, abs=1e-4)
    suite = SensorSuite.from_config(cfg, noise=False)
    east = collect(suite, [0.0], initial_state(yaw=math.pi / 2), np.zeros(12))[MagSample][0].field
    # nose east: forward reads the east component, right (south) reads minus north
    assert np.allclose(east, (0.01669, -0.4487, 0.89353), atol=1e-12)
    # and with noise the mean is the same
    suite = SensorSuite.from_config(cfg, seed=3)
    noisy = np.array([s.field for s in collect(suite, np.arange(4000) * 0.004,
                                                initial_state(yaw=math.pi / 2), np.zeros(12))[MagSample]])
    assert np.allclose(noisy.mean(axis=0), east, atol=4 * 0.005 / math.sqrt(4000))


def test_accelerometer_reads_specific_force_from_the_dynamics(cfg, vehicle, g):
    # hover: the thrust cancels gravity, a = 0, the accelerometer reads -g on z (up thrust)
    v = motors_from_virtual(np.array([hover_tau_thrust(vehicle, g), 0, 0, 0]), vehicle)
    s = initial_state((0, 0, -10.0))
    suite = SensorSuite.from_config(cfg, noise=False)
    imu = collect(suite, [0.0], s, lambda: state_derivative(s, v, vehicle, g))[ImuSample][0]
    assert np.allclose(imu.accel, (0.0, 0.0, -g), atol=1e-12)
    # free fall reads zero; a tilted hover reads the thrust along -z body
    suite = SensorSuite.from_config(cfg, noise=False)
    imu = collect(suite, [0.0], s, state_derivative(s, np.zeros(4), vehicle, g))[ImuSample][0]
    assert np.allclose(imu.accel, 0.0, atol=1e-12)
    s = initial_state()
    s[6:9] = (0.2, -0.1, 0.7)
    suite = SensorSuite.from_config(cfg, noise=False)
    imu = collect(suite, [0.0], s, state_derivative(s, v, vehicle, g))[ImuSample][0]
    thrust = vehicle.T_max * float(np.sum(v))
    assert np.allclose(imu.accel, (0.0, 0.0, -thrust / vehicle.mass), atol=1e-12)


def test_rates_and_ordering_at_1khz(cfg):
    suite = SensorSuite.from_config(cfg, seed=4)
    counts = {ImuSample: 0, MagSample: 0, BaroSample: 0, GpsSample: 0}
    imu_t = []
    for i in range(2000):
        t = i * 1e-3
        out = suite.update(t, initial_state(), np.zeros(12))
        if out:
            assert isinstance(out[-1], ImuSample) or not any(isinstance(s, ImuSample) for s in out)
        for s in out:
            counts[type(s)] += 1
            if isinstance(s, ImuSample):
                imu_t.append(s.t)
        assert suite.next_time > t
    assert counts[ImuSample] == counts[MagSample] == 500      # 250 Hz over 2 s
    assert counts[BaroSample] == 100                          # 50 Hz
    assert counts[GpsSample] == 34                            # arrivals at 0.31, 0.36, ..., 1.96
    assert np.allclose(np.diff(imu_t), 0.004)


def test_mag_rate_samples_the_magnetometer_apart_and_leaves_the_other_sensors_alone(cfg):
    """``mag_rate`` 50 Hz (PX4 SIH's SensorMagSim): one magnetometer sample at each k / 50 s, with the IMU
    sample due then; every other sample, noise included, as with the magnetometer at the IMU rate (each
    sensor draws from its own stream)."""
    every = SensorSuite.from_config(cfg, seed=4)
    apart = SensorSuite(dataclasses.replace(cfg.sensors, mag_rate=50.0), cfg.magnetic_field, cfg.home, seed=4)
    mags, others = [], {0: [], 1: []}
    for i in range(2000):
        t = i * 1e-3
        for k, suite in enumerate((every, apart)):
            out = suite.update(t, initial_state(), np.zeros(12))
            others[k] += [s for s in out if not isinstance(s, MagSample)]
            if k == 1:
                mags += [s for s in out if isinstance(s, MagSample)]
                if mags and mags[-1].t == t:
                    assert isinstance(out[-1], ImuSample) and out[-1].t == t  # taken with the IMU sample
    assert len(mags) == 100 and np.allclose([m.t for m in mags], np.arange(100) * 0.02)
    assert others[0] == others[1]


def test_state_dot_callable_is_only_called_when_the_imu_samples(cfg):
    suite = SensorSuite.from_config(cfg, seed=0)
    calls = []

    def sd():
        calls.append(1)
        return np.zeros(12)

    for i in range(100):
        suite.update(i * 1e-3, initial_state(), sd)
    assert len(calls) == 25


def test_same_seed_same_samples_other_seed_other_samples(cfg):
    def run(seed):
        suite = SensorSuite.from_config(cfg, seed=seed)
        return [s for i in range(500) for s in suite.update(i * 1e-3, initial_state(), np.zeros(12))]

    a, b, c = run(5), run(5), run(6)
    assert a == b
    assert a != c


def test_bias_and_random_walk_options(cfg):
    dt = 0.004
    sp = dataclasses.replace(cfg.sensors, accel_noise=0.0, gyro_noise=0.0, accel_bias=0.2,
                             gyro_bias=0.0, gyro_bias_walk=0.01)
    suite = SensorSuite(sp, cfg.magnetic_field, cfg.home, seed=9)
    b0 = np.array(suite.accel_bias)
    assert np.all(b0 != 0.0)
    imu = collect(suite, np.arange(20000) * dt, initial_state(), np.zeros(12))[ImuSample]
    acc = np.array([s.accel for s in imu])
    assert np.allclose(acc - (0, 0, -cfg.home.gravity), b0, atol=1e-12)  # constant bias
    gyr = np.array([s.gyro for s in imu])
    steps = np.diff(gyr, axis=0)  # the walk's increments: std walk * sqrt(dt)
    assert np.allclose(steps.std(axis=0), 0.01 * math.sqrt(dt), rtol=0.05)


def test_noise_off_gives_ideal_sensors(cfg):
    sp = dataclasses.replace(cfg.sensors, accel_bias=1.0, gyro_bias_walk=1.0, gps_pos_noise=1.0)
    suite = SensorSuite(sp, cfg.magnetic_field, cfg.home, seed=1, noise=False)
    out = collect(suite, np.arange(400) * 1e-3, initial_state(), np.zeros(12))
    assert all(s.accel == (0.0, 0.0, -cfg.home.gravity) and s.gyro == (0.0, 0.0, 0.0)
               for s in out[ImuSample])
    assert all(s.altitude == 0.0 for s in out[BaroSample])


def test_standard_atmosphere():
    assert pressure_from_altitude(0.0) == pytest.approx(1013.25)
    assert pressure_from_altitude(1000.0) == pytest.approx(898.75, abs=0.05)  # ISA table
    assert altitude_from_pressure(pressure_from_altitude(155.0)) == pytest.approx(155.0, abs=1e-9)


def test_per_axis_noise_of_px4_sih_sensor_file(cfg):
    """configs/px4_sensors/sih.yaml: each axis's std is the scalar times its factor (SIH's stds)."""
    from px4_smc.model.px4_airframe import load_airframe, load_px4_sensors

    sih, est = load_px4_sensors("sih")
    assert load_airframe("sih_quadx").sensors == sih  # the SIH airframe names it
    assert load_airframe("jmavsim_iris").sensors is None
    assert est["horizon_delay"] == 0.152  # EKF2's fusion horizon (EKF2_DELAY_MAX's IMU buffer)
    assert est["gps_pos_noise"] == pytest.approx(0.9) and est["gps_hgt_noise"] == pytest.approx(1.78)
    assert est["output_tau_pos"] == 0.25 and est["output_tau_vel"] == 0.25  # EKF2_TAU_POS, EKF2_TAU_VEL
    assert sih.mag_rate == 50.0  # SensorMagSim
    assert not sih.isotropic and cfg.sensors.isotropic
    n = 40_000
    sp = dataclasses.replace(sih, imu_rate=250.0, baro_rate=250.0, gps_interval=0.004)
    suite = SensorSuite(sp, cfg.magnetic_field, cfg.home, seed=3)
    state = initial_state((10.0, -5.0, -20.0), yaw=0.5)
    state[3:6] = (1.0, -2.0, 0.5)
    sd = np.zeros(12)
    out = collect(suite, np.arange(n) * 0.004, state, sd)
    acc = np.array([s.accel for s in out[ImuSample]])
    gyr = np.array([s.gyro for s in out[ImuSample]])
    mag = np.array([s.field for s in out[MagSample]])
    h = cfg.home
    pos = np.array([geodetic_to_ned(s.lat, s.lon, s.alt, h.lat, h.lon, h.alt) for s in out[GpsSample]])
    vel = np.array([s.vel_ned for s in out[GpsSample]])
    for x, want in ((acc, (0.5, 1.7, 1.4)), (gyr, (0.14, 0.07, 0.03)), (mag, (0.02, 0.02, 0.03)),
                    (pos, (0.2, 0.135, 0.5)), (vel, (0.06, 0.077, 0.158))):
        assert np.allclose(x.std(axis=0), want, rtol=0.03)
    alt = np.array([s.altitude for s in out[BaroSample]])
    assert alt.std() == pytest.approx(0.087, rel=0.03)

"""scripts/px4_sitl_campaign.py: how much accelerometer noise two PX4 SITL flights share (``--stagger``'s check).

PX4 SIH seeds its noise with ``srand(1234)`` at every boot, so fresh-boot flights that arm at the same time
after boot fly on the same noise. The check differences ``sensor_combined``'s y accelerometer from arming on
and takes the largest |correlation| over lags of +-50 samples. Here on logs written for the test: one noise
flown twice (shifted by a few samples, over a different motion), and two independent noises.
"""

import numpy as np
from campaign_script import load_campaign_script

from px4_smc.logs.px4_topics import PX4_TOPIC_SCHEMAS
from px4_smc.logs.ulog_writer import ULogWriter

ARMED = (("timestamp", "uint64_t"), ("armed", "bool"))


def _log(path, noise, shift, motion, arm_s=2.0):
    """A 250 Hz sensor_combined whose y specific force is ``motion(t)`` plus ``noise`` from sample ``shift``
    on, armed at ``arm_s``."""
    n = len(noise) - shift
    with ULogWriter(path, start_timestamp_us=0) as w:
        sc = w.add_topic("sensor_combined", PX4_TOPIC_SCHEMAS["sensor_combined"])
        arm = w.add_topic("actuator_armed", ARMED)
        arm.write(1000, armed=False)
        arm.write(int(arm_s * 1e6), armed=True)
        for k in range(n):
            t = 4000 * (k + 1)
            sc.write(t, gyro_rad=[0.0, 0.0, 0.0], accelerometer_m_s2=[0.0, motion(t / 1e6) + noise[k + shift], -9.81])
    return path


def test_shared_noise_reads_near_one_and_independent_noise_near_zero(tmp_path):
    c = load_campaign_script()
    rng = np.random.default_rng(3)
    a = rng.normal(0.0, 1.7, 9000)  # SIH's y accelerometer noise, 36 s at 250 Hz
    b = rng.normal(0.0, 1.7, 9000)
    log_a = _log(tmp_path / "a.ulg", a, 0, lambda t: 2.0 * np.sin(2.0 * np.pi * 0.4 * t))
    same = _log(tmp_path / "same.ulg", a, 3, lambda t: 1.0 * np.sin(2.0 * np.pi * 0.7 * t))
    other = _log(tmp_path / "other.ulg", b, 0, lambda t: 2.0 * np.sin(2.0 * np.pi * 0.4 * t))
    assert c.imu_noise_correlation(log_a, same) > 0.95
    assert c.imu_noise_correlation(log_a, other) < 0.1
    assert c.imu_noise_correlation(log_a, log_a) > 0.999

"""The node's vehicle-clock model (px4_smc.offboard.delay): offset, rate, jumps, trust."""

from __future__ import annotations

import math

import numpy as np
import pytest

from px4_smc.offboard.delay import ClockModel, DelayCompensator


def _sync(dc: DelayCompensator, w: float, v_of_w, up: float, down: float) -> bool:
    ts1 = dc.timesync_request(int(w * 1e9))
    return dc.on_timesync(int(v_of_w(w + up) * 1e9), ts1, int((w + up + down) * 1e9))


@pytest.mark.parametrize("rate", [0.5, 0.7, 1.0, 2.0])
def test_rate_and_offset_from_timesync(rate):
    """A vehicle clock at ``rate`` x wall time with an offset: the fit recovers both (1 ms symmetric link)."""
    v_of_w = lambda w: 3.0 + rate * (w - 1000.0)  # noqa: E731
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01)
    for k in range(40):
        assert _sync(dc, 1000.0 + 0.1 * k, v_of_w, 0.0005, 0.0005)
    cm = dc.clock_model
    assert abs(cm.rate - rate) < 1e-9
    assert abs(cm.vehicle_time(1010.0) - v_of_w(1010.0)) < 1e-9
    # a sample stamped 2 ms (vehicle) before it arrived, predicted over age + uplink (in vehicle time)
    w_arr = 1004.0
    stamp = v_of_w(w_arr) - 0.002
    h = dc.horizon(stamp, int(w_arr * 1e9), int(w_arr * 1e9))
    assert abs(h - (0.002 + rate * 0.0005)) < 1e-6


def test_constant_offset_does_not_read_as_growing_delay():
    """The jMAVSim failure: at 0.7x the old offset-only estimate put every horizon at its clip."""
    rate = 0.7
    v_of_w = lambda w: rate * w  # noqa: E731
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01)
    hs = []
    w = 10.0
    for k in range(3000):  # 30 s of 100 Hz telemetry, TIMESYNC at 10 Hz
        w = 10.0 + 0.01 * k
        if k % 10 == 0:
            _sync(dc, w, v_of_w, 0.0003, 0.0003)
        hs.append(dc.horizon(v_of_w(w - 0.0003), int(w * 1e9), int(w * 1e9)))
    hs = np.array(hs[200:])
    assert np.all(hs < 0.002) and np.all(hs > 0.0)
    assert dc.stats["clock_resets"] == 0 and dc.stats["horizon_clipped"] == 0


def test_no_prediction_until_the_fit_spans_enough_and_events_say_so():
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01)
    v_of_w = lambda w: w - 50.0  # noqa: E731
    assert dc.horizon(0.0, int(50.005e9), int(50.005e9)) == 0.0  # nothing fitted yet
    for k in range(5):
        _sync(dc, 50.0 + 0.1 * k, v_of_w, 0.001, 0.001)
    assert dc.horizon(0.45, int(50.455e9), int(50.455e9)) == 0.0  # 0.4 s of fit: not yet
    assert not dc.events
    for k in range(5, 15):
        _sync(dc, 50.0 + 0.1 * k, v_of_w, 0.001, 0.001)
    h = dc.horizon(1.45, int(51.455e9), int(51.455e9))
    assert 0.0 < h < 0.01
    assert len(dc.events) == 1 and dc.events[0].startswith("delay compensation on: vehicle clock rate 1.0000")


def test_clock_jump_restarts_the_fit_and_turns_prediction_off():
    """A reboot (vehicle time back to 0) or a jump: the reply disagrees, the window restarts, h = 0."""
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01)
    for k in range(20):
        _sync(dc, 100.0 + 0.1 * k, lambda w: w - 90.0, 0.001, 0.001)
    assert dc.horizon(11.9, int(101.905e9), int(101.905e9)) > 0.0
    reboot = lambda w: w - 102.0  # noqa: E731  vehicle time restarts at wall 102
    assert _sync(dc, 102.1, reboot, 0.001, 0.001)  # ours, and it disagrees with the fit
    assert dc.stats["clock_resets"] == 1
    assert dc.horizon(0.15, int(102.155e9), int(102.155e9)) == 0.0
    assert any("jumped" in e for e in dc.events)
    for k in range(2, 20):
        _sync(dc, 102.0 + 0.1 * k, reboot, 0.001, 0.001)
    assert 0.0 < dc.horizon(1.95, int(103.955e9), int(103.955e9)) < 0.01


def test_a_horizon_beyond_the_link_for_long_means_the_model_is_wrong():
    """Telemetry claiming to be far older than any round trip: clipped, then the model is rebuilt."""
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01, untrust_after=5)
    v_of_w = lambda w: w  # noqa: E731
    for k in range(20):
        _sync(dc, 0.1 * k, v_of_w, 0.001, 0.001)
    bound = dc.horizon_bound()
    assert abs(bound - (0.002 + 0.02)) < 1e-9
    hs = [dc.horizon(2.0 + 0.01 * k - 0.2, int((2.0 + 0.01 * k) * 1e9), int((2.0 + 0.01 * k) * 1e9))
          for k in range(6)]
    assert hs[:4] == [pytest.approx(bound)] * 4 and hs[4] == 0.0
    assert dc.stats["clock_resets"] == 1 and any("beyond the link" in e for e in dc.events)


def test_telemetry_envelope_without_timesync():
    """No TIMESYNC replies: rate from the stamps against arrivals, offset at the freshest sample."""
    cm = ClockModel()
    rng = np.random.default_rng(0)
    for k in range(500):
        w = 5.0 + 0.01 * k
        cm.add_telemetry(w, 0.7 * w + 1.0 - 0.7 * (0.001 + abs(rng.normal(0, 0.002))))
    assert cm.source == "telemetry"
    assert abs(cm.rate - 0.7) < 0.01
    assert cm.trusted()[0]
    v = cm.vehicle_time(9.99)
    assert -0.002 < v - (0.7 * 9.99 + 1.0) < 0.002
    assert math.isnan(ClockModel().vehicle_time(1.0))


def test_time_boot_ms_wrapped_against_a_full_timesync_clock():
    """jMAVSim lockstep: PX4's clock counts from the Unix epoch; TIMESYNC carries it whole (ns), while
    time_boot_ms (uint32 ms) is it modulo 2^32 ms. The horizon is taken on the telemetry's time base."""
    from px4_smc.offboard.delay import TIME_BOOT_WRAP_S

    epoch = 1_797_000_000.0
    v_of_w = lambda w: epoch + (w - 100.0)  # noqa: E731
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01)
    for k in range(20):
        _sync(dc, 100.0 + 0.1 * k, v_of_w, 0.0002, 0.0002)
    w = 102.0
    stamp = (v_of_w(w) - 0.003) % TIME_BOOT_WRAP_S
    hs = [dc.horizon(stamp + 0.01 * i, int((w + 0.01 * i) * 1e9), int((w + 0.01 * i) * 1e9)) for i in range(30)]
    assert all(abs(h - 0.0032) < 1e-4 for h in hs), hs[:3]
    assert dc.stats["clock_resets"] == 0 and dc.stats["horizon_clipped"] == 0
    # and the prediction replays the commands on the same base
    dc.on_command(int((w + 0.28) * 1e9), (1.0, 0.0, 0.0, 0.0), 1.0 * 9.81 / 20.0)
    pos, vel, h = dc.predict(stamp + 0.3, int((w + 0.3) * 1e9), int((w + 0.3) * 1e9), (0.0, 0.0, 0.0), (1.0, 0, 0))
    assert abs(h - 0.0032) < 1e-4 and abs(pos[0] - h) < 1e-6


def test_a_round_trip_beyond_what_the_prediction_covers_turns_it_off():
    """jMAVSim with its machine's CPU starved (2026-12-22): TIMESYNC round trips of 0.3-0.6 s on loopback.
    The horizon's bound then exceeds the 0.25 s the prediction covers; predicting over the clip is neither
    the state the command acts on nor the one measured, so the prediction is off, and says why."""
    v_of_w = lambda w: w - 100.0  # noqa: E731
    dc = DelayCompensator(1.0, 20.0, sample_period_s=0.01)
    w = 100.0
    for k in range(300):  # 3 s of a healthy 1 ms link: prediction on
        w = 100.0 + 0.01 * k
        if k % 10 == 0:
            _sync(dc, w, v_of_w, 0.0005, 0.0005)
        h = dc.horizon(v_of_w(w - 0.001), int(w * 1e9), int(w * 1e9))
    assert 0.0 < h < 0.01 and any("delay compensation on" in e for e in dc.events)
    _sync(dc, w + 0.01, v_of_w, 0.2, 0.2)  # one reply after a 0.4 s round trip
    w += 0.5
    h = dc.horizon(v_of_w(w - 0.3), int(w * 1e9), int(w * 1e9))
    assert h == 0.0
    assert "round trip 400 ms" in dc.events[-1] and "beyond the 0.250 s" in dc.events[-1]
    # the slow reply stays in the 10 s window: no prediction until it has left it
    for k in range(1, 900):
        w2 = w + 0.01 * k
        if k % 10 == 0:
            _sync(dc, w2, v_of_w, 0.0005, 0.0005)
        assert dc.horizon(v_of_w(w2 - 0.001), int(w2 * 1e9), int(w2 * 1e9)) == 0.0
    for k in range(900, 1300):
        w2 = w + 0.01 * k
        if k % 10 == 0:
            _sync(dc, w2, v_of_w, 0.0005, 0.0005)
        h = dc.horizon(v_of_w(w2 - 0.001), int(w2 * 1e9), int(w2 * 1e9))
    assert 0.0 < h < 0.01 and "delay compensation on" in dc.events[-1]

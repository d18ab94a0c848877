"""The thin-telemetry measure (px4_smc.offboard.telemetry_gaps): closed-form shares, its hysteresis, and the
position stamps the node logged on jMAVSim, quiet and starved (2026-12-22, PX4 SITL, lockstep)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from px4_smc.offboard.telemetry_gaps import GapMonitor, GapWatch

STAMPS = Path(__file__).resolve().parents[1] / "data" / "jmavsim_position_stamps.npz"


def _feed(times, watch=GapWatch()):
    m = GapMonitor(watch)
    return m, [(v, t) for t in times if (v := m.update(float(t))) is not None]


def test_share_is_the_time_in_long_gaps():
    m = GapMonitor(GapWatch(gap_s=0.05, window_s=1.0, enter_share=1.0))
    for t in (0.0, 0.01, 0.02, 0.22, 0.23, 0.53):  # gaps of 0.2 and 0.3 s, the rest 10 ms
        m.update(t)
    assert m.share(0.53) == pytest.approx(0.5)
    assert m.share(1.25) == pytest.approx(0.3 - 0.02)  # the window [0.25, 1.25] keeps 0.28 s of the 0.3 s gap
    assert m.share(1.6) == 0.0


def test_a_steady_stream_and_one_late_sample_do_not_trip_it():
    t = np.arange(0.0, 10.0, 0.01)
    assert _feed(t)[1] == []
    assert _feed(np.arange(0.0, 10.0, 0.04))[1] == []  # 25 Hz: the law flew the step unchanged
    late = np.concatenate([t[t < 5.0], t[t >= 5.184]])  # one 184 ms gap: 18 % of a second
    assert _feed(late)[1] == []


def test_bursts_trip_it_and_a_clean_second_hands_back():
    # 100 ms of samples at 10 ms, then a 150 ms gap, from 2 s to 5 s; clean before and after
    t = [k * 0.01 for k in range(200)]
    s = 2.0
    while s < 5.0:
        t += [s + 0.01 * k for k in range(10)]
        s += 0.25
    t += [5.0 + 0.01 * k for k in range(300)]
    m, ev = _feed(np.array(t))
    assert [v for v, _ in ev] == ["thin", "recovered"]
    (_, t_thin), (_, t_back) = ev
    assert 2.0 < t_thin < 2.8  # the second gap puts 2 x 0.15 s in the window
    assert t_back == pytest.approx(6.0, abs=0.011)  # 1 s after the last long gap (it ended at 5.0 s)
    assert not m.thin


def test_jmavsim_quiet_and_starved():
    """The quiet flight never trips it; the starved one trips as its stream turned to bursts (19 s of
    the flight's vehicle time, where PX4 applied the node's setpoints 0.5-0.9 s after the sample they
    answered) and hands back when it was clean again."""
    d = np.load(STAMPS)
    quiet = d["quiet_stamp_us"] * 1e-6
    assert _feed(quiet)[1] == []
    starved = d["starved_stamp_us"] * 1e-6
    _, ev = _feed(starved)
    assert [v for v, _ in ev] == ["thin", "recovered"]
    t0 = starved[0]
    assert 19.0 < ev[0][1] - t0 < 20.5 and 24.0 < ev[1][1] - t0 < 27.0, [(v, t - t0) for v, t in ev]


def test_watch_refuses_nonsense():
    for kw in ({"gap_s": 0.0}, {"window_s": -1.0}, {"recover_s": float("nan")}, {"enter_share": 0.0},
               {"enter_share": 1.5}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            GapWatch(**kw)

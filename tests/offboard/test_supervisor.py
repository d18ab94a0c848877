"""The supervisor never lets a non-finite or out-of-range setpoint through."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from px4_smc.frames import quat_to_euler
from px4_smc.offboard.supervisor import (
    FLAG_NONFINITE_ANGLE, FLAG_THRUST_CLIPPED, FLAG_TILT_LIMITED, SafetyLimits, inside_geofence,
    supervise_attitude, supervise_position, tilt_of,
)

anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=64)
limits_st = st.builds(
    lambda tilt, lo, span: SafetyLimits(tilt_max_deg=tilt, thrust_min=lo, thrust_max=min(1.0, lo + span)),
    st.floats(1.0, 89.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))


def _tilt_of_q(q):
    w, x, y, z = q
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))  # body z vs NED z


@settings(max_examples=400, deadline=None)
@given(anyfloat, anyfloat, anyfloat, anyfloat, anyfloat, anyfloat, limits_st)
def test_attitude_always_safe(phi, theta, psi, thrust, fb_yaw, fb_thrust, limits):
    out = supervise_attitude(phi, theta, psi, thrust, limits, fallback_yaw=fb_yaw, fallback_thrust=fb_thrust)
    assert all(math.isfinite(v) for v in (*out.q, out.thrust, *out.euler))
    assert abs(sum(v * v for v in out.q) - 1.0) < 1e-9
    assert 0.0 <= limits.thrust_min <= out.thrust <= limits.thrust_max <= 1.0
    tmax = math.radians(limits.tilt_max_deg)
    assert tilt_of(out.euler[0], out.euler[1]) <= tmax + 1e-9
    assert _tilt_of_q(out.q) <= tmax + 1e-6


def test_attitude_passes_good_demands_unchanged():
    out = supervise_attitude(0.1, -0.2, 1.0, 0.49, SafetyLimits())
    assert out.flags == 0 and out.thrust == 0.49
    assert quat_to_euler(out.q) == pytest.approx((0.1, -0.2, 1.0), abs=1e-12)


def test_attitude_flags():
    lim = SafetyLimits(tilt_max_deg=30.0)
    assert supervise_attitude(math.nan, 0.0, 0.0, 0.5, lim).flags & FLAG_NONFINITE_ANGLE
    assert supervise_attitude(1.0, 1.0, 0.0, 0.5, lim).flags & FLAG_TILT_LIMITED
    assert supervise_attitude(0.0, 0.0, 0.0, 3.0, lim).flags & FLAG_THRUST_CLIPPED
    assert supervise_attitude(0.0, 0.0, 0.0, math.inf, lim).thrust == 0.0


@settings(max_examples=200, deadline=None)
@given(st.tuples(anyfloat, anyfloat, anyfloat), st.tuples(anyfloat, anyfloat, anyfloat), anyfloat,
       st.tuples(anyfloat, anyfloat, anyfloat))
def test_position_always_safe(pos, vel, yaw, fb):
    lim = SafetyLimits()
    out = supervise_position(pos, vel, yaw, lim, fallback_position=fb)
    assert all(math.isfinite(v) for v in (*out.position, *out.velocity, out.yaw))
    assert inside_geofence(out.position, lim)


def test_geofence():
    lim = SafetyLimits(geofence_min=(-1, -1, -2), geofence_max=(1, 1, 0.5))
    assert inside_geofence((0, 0, -1), lim)
    assert not inside_geofence((0, 2, -1), lim)
    assert not inside_geofence((math.nan, 0, 0), lim)


@pytest.mark.parametrize("kw", [dict(tilt_max_deg=0.0), dict(tilt_max_deg=90.0), dict(thrust_min=0.6, thrust_max=0.5),
                                dict(thrust_max=1.5), dict(telemetry_timeout_s=0.0), dict(failsafe_action="rtl")])
def test_limits_validate(kw):
    with pytest.raises(ValueError):
        SafetyLimits(**kw)


def test_a_law_output_exactly_at_the_tilt_limit_is_not_a_correction():
    """Eq. (13) scales (u1, u2) to sin(tilt_max): the result is the limit up to rounding, not beyond it."""
    import math

    from px4_smc.control.base import attitude_from_u

    lim = SafetyLimits()
    n = 0
    for k in range(360):
        a = math.radians(k)
        phi, theta = attitude_from_u(5 * math.cos(a), 5 * math.sin(a), 0.3, lim.tilt_max_deg)  # saturated
        out = supervise_attitude(phi, theta, 0.3, 0.5, lim)
        n += bool(out.flags & FLAG_TILT_LIMITED)
        assert out.euler[:2] == (phi, theta)
    assert n == 0


@pytest.mark.parametrize("phi,theta,tmax", [(0.4, 0.4, 30.0), (-0.3, 0.5, 30.0), (0.3, -0.3, 20.0)])
def test_tilt_limit_is_the_laws_limit(phi, theta, tmax):
    """The supervisor's tilt limit is section 2.1's (control.base.limit_tilt, as eq. 13 applies it): the
    thrust axis keeps its horizontal direction and tilts exactly tilt_max; the same demand through
    eq. (13) at yaw 0 gives the same angles."""
    from px4_smc.control.base import attitude_from_u, limit_tilt

    out = supervise_attitude(phi, theta, 0.0, 0.5, SafetyLimits(tilt_max_deg=tmax))
    assert out.flags & FLAG_TILT_LIMITED
    p, t = out.euler[0], out.euler[1]
    h_in = (math.cos(phi) * math.sin(theta), -math.sin(phi))
    h_out = (math.cos(p) * math.sin(t), -math.sin(p))
    assert math.atan2(h_out[1], h_out[0]) == pytest.approx(math.atan2(h_in[1], h_in[0]), abs=1e-12)
    assert tilt_of(p, t) == pytest.approx(math.radians(tmax), abs=1e-12)
    assert (p, t) == attitude_from_u(*h_in, 0.0, tmax)
    h1, h2, limited = limit_tilt(*h_in, tmax)
    assert limited and math.hypot(h1, h2) == pytest.approx(math.sin(math.radians(tmax)), abs=1e-15)
    assert limit_tilt(0.1, 0.2, tmax) == (0.1, 0.2, False)  # inside the cone: untouched


def test_px4_position_law_tilts_at_most_mpc_tiltmax_air():
    """PX4's position law limits its thrust axis with the same guard: a setpoint 60 m away asks for more
    than MPC_TILTMAX_AIR; the attitude it sends tilts exactly that much, in the setpoint's direction."""
    import numpy as np

    from px4_smc.control.px4_position import Px4PositionLaw, Px4Trajectory
    from px4_smc.estimate import StateEstimate

    law = Px4PositionLaw()
    est = StateEstimate(t=0.0, position=np.array([0.0, 0.0, -10.0]), velocity=np.zeros(3),
                        euler=np.zeros(3), rates=np.zeros(3))
    tgt, _, out = law.step(law.initial_state(), est, Px4Trajectory(position=(60.0, 0.0, -10.0), yaw=0.0), 0.01)
    assert math.hypot(out["acc_sp_x"], out["acc_sp_y"]) > 9.81 * math.tan(math.radians(law.params.MPC_TILTMAX_AIR))
    phi, theta, _ = tgt.euler
    assert tilt_of(phi, theta) == pytest.approx(math.radians(law.params.MPC_TILTMAX_AIR), abs=1e-12)
    assert abs(phi) < 1e-12 and theta < 0.0  # north: nose down
    small, _, _ = law.step(law.initial_state(), est, Px4Trajectory(position=(0.5, 0.0, -10.0), yaw=0.0), 0.01)
    assert 0.0 < tilt_of(*small.euler[:2]) < math.radians(law.params.MPC_TILTMAX_AIR)

"""The fake vehicle's compiled path (sitl.physics) against its readable reference path.

The same scripted flight (arm in OFFBOARD, attitude setpoints with a climb, a tilt
and a yaw step, a disturbance, then PX4's own position control in HOLD) is flown
with ``physics="compiled"`` and ``physics="reference"``, noise-free; the true
trajectories must agree within 1e-9 at every control step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from px4_smc.config import load_config
from px4_smc.frames import euler_to_quat
from sitl.core import VehicleCore
from sitl.scripted import scripted_flight


def _fly(physics: str, inner: str, estimator: str) -> tuple[np.ndarray, list]:
    cfg = load_config(sets=[f"simulation.estimator={estimator}", "simulation.noise=false"])
    core = VehicleCore(cfg, inner=inner, physics=physics, seed=3)
    rows, imu = [], []

    def frame(c):
        rows.append(c.state.copy())
        imu.append(c.imu)

    scripted_flight(core, frame)  # 3 s of attitude frames, 1 s of AUTO.LOITER
    return np.array(rows), imu


@pytest.mark.parametrize("inner,estimator", [("px4", "truth"), ("smc", "ekf")])
def test_compiled_path_flies_the_reference_trajectory(inner, estimator):
    ref, imu_ref = _fly("reference", inner, estimator)
    fast, imu_fast = _fly("compiled", inner, estimator)
    assert np.all(np.isfinite(ref))
    assert np.ptp(ref[:, 2]) > 0.1 and np.ptp(ref[:, 8]) > 0.1  # it climbed and turned
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)
    # the same sensor samples at the same times
    for a, b in zip(imu_ref, imu_fast):
        assert a.t == b.t
        assert max(abs(x - y) for x, y in zip(a.accel + a.gyro, b.accel + b.gyro)) <= 1e-9


def test_compiled_path_resets_a_non_finite_state_like_the_reference():
    out = {}
    for physics in ("reference", "compiled"):
        core = VehicleCore(load_config(sets=["simulation.noise=false"]), physics=physics)
        core.advance(4)
        core.state = core.state.copy()
        core.state[10] = math.nan  # (math.sin(inf) raises in the reference path; NaN propagates)
        core.advance(9)
        out[physics] = core.state.copy()
        assert np.all(np.isfinite(core.state))
        # the stepping core's divergence policy, said out loud: once, CRITICAL, at the first step
        assert core.divergences == 1
        assert [(sev, text) for _, sev, text in core.statustexts] == [
            (2, "Simulator: plant diverged at t=0.005 s, reset to rest")]
    np.testing.assert_array_equal(out["compiled"], out["reference"])


@pytest.mark.parametrize("physics", ["reference", "compiled"])
def test_a_flight_that_diverges_in_the_air_is_disarmed_at_rest_where_it_was(physics):
    """A state that stops being finite mid-air (between control steps): the plant restarts at rest at the
    last finite state, the motors stop, the vehicle disarms and says why; a vehicle far away (1 km up, as
    sitl.calibration replays PX4's flights) has not diverged."""
    core = VehicleCore(load_config(sets=["simulation.noise=false"]), physics=physics)
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    dec = M.MAVLink(None)

    def send(msg):
        core.handle(dec.decode(bytearray(msg.pack(mav))), "onboard")

    q = [float(c) for c in euler_to_quat(0.0, 0.0, 0.0)]
    send(mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
    send(mav.set_attitude_target_encode(core.time_boot_ms, 1, 1, 7, q, 0, 0, 0, 0.9))
    core.advance(20)
    send(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert core.armed
    for _ in range(50):
        send(mav.set_attitude_target_encode(core.time_boot_ms, 1, 1, 7, q, 0, 0, 0, 0.9))
        core.advance(10)
    assert core.state[2] < -0.5 and core.armed  # climbing
    core.state = core.state.copy()
    core.state[0] = 1500.0  # far away: flies on
    core.advance(10)
    assert core.divergences == 0 and core.armed
    core.advance(1 + (-core.k) % core.ratio)  # one step past a control step
    core.state = core.state.copy()
    last = core.state.copy()
    core.state[4] = math.inf  # the next step's state is not finite
    core.advance(10)
    assert core.divergences == 1 and not core.armed
    assert np.all(core.motors == 0.0)
    texts = [text for _, _, text in core.statustexts]
    assert any(t.startswith("Simulator: plant diverged") for t in texts)
    assert "Disarmed: simulation diverged" in texts
    assert np.all(np.isfinite(core.state))
    assert core.state[0] == pytest.approx(last[0], abs=1e-6)  # at rest where it was, now falling
    assert core.state[2] == pytest.approx(last[2], abs=0.05) and core.state[5] > 0.0


def test_compiled_path_sends_the_reference_telemetry():
    """Same messages, same order, same fields (streams are sent inside physics chunks)."""
    out = {}
    for physics in ("reference", "compiled"):
        core = VehicleCore(load_config(sets=["simulation.noise=false"]), physics=physics)
        mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        dec = M.MAVLink(None)
        core.handle(dec.decode(bytearray(mav.command_long_encode(1, 1, 511, 0, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                                                                   3333, 0, 0, 0, 0, 0).pack(mav))), "onboard")
        core.handle(dec.decode(bytearray(mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0).pack(mav))))
        msgs = []
        for i in range(150):
            q = [float(c) for c in euler_to_quat(0.02, 0.0, 0.1)]
            core.handle(dec.decode(bytearray(mav.set_attitude_target_encode(core.time_boot_ms, 1, 1, 7, q, 0, 0, 0,
                                                                             0.7).pack(mav))), "onboard")
            if i == 2:
                core.handle(dec.decode(bytearray(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                                                 .pack(mav))), "onboard")
            core.advance(9)
            msgs += [(m.get_type(), sorted((k, v) for k, v in m.to_dict().items() if k != "mavpackettype"))
                     for m, _ in core.outbox]
            core.outbox.clear()
        out[physics] = msgs
    ref, fast = out["reference"], out["compiled"]
    assert [m[0] for m in fast] == [m[0] for m in ref] and len(ref) > 500
    for (name, a), (_, b) in zip(fast, ref):
        for (ka, va), (kb, vb) in zip(a, b):
            assert ka == kb
            if isinstance(va, float):
                assert va == pytest.approx(vb, abs=1e-9, nan_ok=True), (name, ka)
            else:
                assert va == vb, (name, ka)

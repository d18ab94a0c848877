"""The fake vehicle as a PX4 predictor: PX4's logged attitude setpoints replayed through the fake.

The inner-loop identification flights of PX4 SITL (``../shared/px4-sitl-flights/sysid_*_px4.ulg.xz``,
jMAVSim iris and SIH quadx, PX4 main f2471861) are decompressed into ``tmp_path``; their
``vehicle_attitude_setpoint`` (q_d, thrust_body) is flown open loop by ``VehicleCore(airframe=...)``
and both PX4's ``vehicle_attitude`` and the fake's attitude are measured the same way
(:func:`sitl.calibration.step_responses`: 10-90 % rise, overshoot, 5 % settling from the step)
for the roll +10, pitch +10, roll +20 and yaw +90 steps.

Agreement: rise and settling within 15 % of PX4's; overshoot within 15 % of PX4's or
1.5 percentage points, whichever is larger (jMAVSim's roll and pitch overshoot by under 1 %).
Skipped when the logs are not there (a checkout without ../shared).
"""

from __future__ import annotations

import lzma
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from px4_smc.model.px4_airframe import AIRFRAME_DIR, AIRFRAMES, allocation_matrix, load_airframe

FLIGHTS = Path(__file__).resolve().parents[2].parent / "shared" / "px4-sitl-flights"
LOGS = {"jmavsim_iris": "sysid_jmavsim_px4.ulg.xz", "sih_quadx": "sysid_sih_px4.ulg.xz"}
REL_TOL = 0.15
OVERSHOOT_FLOOR_PP = 1.5


def _log(name: str, tmp_path: Path) -> Path:
    src = FLIGHTS / LOGS[name]
    if not src.exists():
        pytest.skip(f"{src} not present")
    out = tmp_path / src.name[:-3]
    with lzma.open(src) as f, open(out, "wb") as g:
        shutil.copyfileobj(f, g)
    return out


@pytest.mark.parametrize("name", AIRFRAMES)
def test_fake_vehicle_predicts_px4_step_responses(name, tmp_path):
    from sitl.calibration import read_sysid_log, replay, step_responses

    flight = read_sysid_log(_log(name, tmp_path))
    px4 = step_responses(flight, flight.t_att, flight.euler_att)
    assert set(px4) == {"roll +10", "pitch +10", "roll +20", "yaw +90"}
    t0 = flight.steps[0][1] - 1.0
    t1 = max(s[1] for s in flight.steps if s[0] == 2) + 3.0
    t, e = replay(name, flight, t0, t1)
    fake = step_responses(flight, t, e)
    bad = []
    for label, (rise, os_, settle) in px4.items():
        f_rise, f_os, f_settle = fake[label]
        assert all(math.isfinite(x) for x in (rise, settle, f_rise, f_settle)), (label, px4[label], fake[label])
        if abs(f_rise - rise) > REL_TOL * rise:
            bad.append(f"{label} rise {f_rise:.3f} s vs PX4 {rise:.3f} s")
        if abs(f_os - os_) > max(REL_TOL * os_, OVERSHOOT_FLOOR_PP):
            bad.append(f"{label} overshoot {f_os:.1f} % vs PX4 {os_:.1f} %")
        if abs(f_settle - settle) > REL_TOL * settle:
            bad.append(f"{label} settling {f_settle:.2f} s vs PX4 {settle:.2f} s")
    assert not bad, f"{name}: " + "; ".join(bad)


@pytest.mark.parametrize("name", AIRFRAMES)
def test_allocation_reproduces_logged_motors(name, tmp_path):
    """PX4's allocation computed from the airframe file's CA_* parameters gives PX4's actuator_motors."""
    from pyulog import ULog

    u = ULog(str(_log(name, tmp_path)), ["actuator_motors", "vehicle_torque_setpoint", "vehicle_thrust_setpoint"])
    d = {ds.name: ds.data for ds in u.data_list}
    am, tq, th = d["actuator_motors"], d["vehicle_torque_setpoint"], d["vehicle_thrust_setpoint"]
    j = np.searchsorted(tq["timestamp_sample"], am["timestamp_sample"])
    k = np.searchsorted(th["timestamp_sample"], am["timestamp_sample"])
    ok = (j < len(tq["timestamp"])) & (k < len(th["timestamp"]))
    j, k = j[ok], k[ok]
    same = (tq["timestamp_sample"][j] == am["timestamp_sample"][ok]) & (th["timestamp_sample"][k] == am["timestamp_sample"][ok])
    X = np.stack([tq["xyz[0]"][j], tq["xyz[1]"][j], tq["xyz[2]"][j], -th["xyz[2]"][k]], 1)[same]
    Y = np.stack([am[f"control[{i}]"][ok] for i in range(4)], 1)[same]
    inside = (Y.min(1) > 0.02) & (Y.max(1) < 0.98)
    assert inside.sum() > 100
    af = load_airframe(name)
    np.testing.assert_allclose(X[inside] @ allocation_matrix(af.px4).T, Y[inside], atol=2e-3)


def test_airframe_compiled_and_reference_paths_agree():
    """The airframe's allocation, lag and saturation feedback ride on both physics paths alike."""
    from px4_smc.frames import euler_to_quat
    from sitl.calibration import LoggedFlight, replay

    q = np.array([euler_to_quat(0.0, 0.0, 0.0), euler_to_quat(math.radians(20), 0.0, math.radians(90))])
    fl = LoggedFlight(t_sp=np.array([0.0, 0.5]), q_sp=q, thrust=np.array([0.49, 0.49]),
                      t_att=np.array([0.0, 1.0]), euler_att=np.zeros((3, 2)), steps=[])
    ta, ea = replay("sih_quadx", fl, 0.0, 1.5, lead=0.2, physics="compiled")
    tb, eb = replay("sih_quadx", fl, 0.0, 1.5, lead=0.2, physics="reference")
    np.testing.assert_allclose(ta, tb)
    np.testing.assert_allclose(ea, eb, atol=1e-6)
    assert ea[0].max() > 15.0 and ea[2].max() > 40.0  # it did fly the steps


def test_bad_airframe_is_one_line(tmp_path):
    from px4_smc.config import ConfigError

    with pytest.raises(ConfigError, match="expected an airframe file"):
        load_airframe("no_such_airframe")
    bad = tmp_path / "bad.yaml"
    src = (AIRFRAME_DIR / "sih_quadx.yaml").read_text()
    bad.write_text(src.replace("  CA_ROTOR2_PX: 1.0\n", ""))
    with pytest.raises(ConfigError, match=r"px4\.CA_ROTOR2_PX") as exc:
        load_airframe(bad)
    assert "\n" not in str(exc.value)
    bad.write_text(src.replace("time_constant: 0.05", "time_constant: -1"))
    with pytest.raises(ConfigError, match=r"motor\.time_constant"):
        load_airframe(bad)


def test_ekf2_position_error_is_the_node_models_inverse():
    """sitl.estimation.Ekf2PositionError takes off what correct_position adds back: over the same samples
    the node's correction of the vehicle's report returns the vehicle's estimate exactly (to rounding),
    and through a 4 m/s dash the report trails the estimate by the model's gain x the low-passed speed."""
    from px4_smc.estimate import StateEstimate
    from px4_smc.estimation.consistency import PositionErrorState, correct_position
    from px4_smc.offboard.profile import load_profile
    from sitl.estimation import Ekf2PositionError

    model = load_profile("jmavsim_iris").ekf_position_error
    emu, st = Ekf2PositionError(model), PositionErrorState()
    worst, lag = 0.0, []
    for k in range(400):  # 4 s at 100 Hz: 1 s at rest, a 1 s ramp to 4 m/s north, 2 s at 4 m/s
        t = 0.01 * k
        v = 4.0 * min(max(t - 1.0, 0.0), 1.0)
        p = 2.0 * min(max(t - 1.0, 0.0), 1.0) ** 2 + 4.0 * max(t - 2.0, 0.0)
        est = StateEstimate(t=t, position=np.array([p, 0.0, -5.0]), velocity=np.array([v, 0.0, 0.0]),
                            euler=np.zeros(3), rates=np.zeros(3))
        rep = emu.apply(est)
        back, st = correct_position(model, st, t, rep.position, rep.velocity)
        worst = max(worst, float(np.max(np.abs(back - est.position))))
        lag.append(est.position[0] - rep.position[0])
        assert rep.position[1] == 0.0 and rep.position[2] == -5.0
    assert worst < 1e-12
    # 2 s into a constant 4 m/s both low-passes have followed most of the way: about (0.135 - 0.036 x 0.7) x 4
    assert 0.40 < lag[-1] < 0.52 and lag[99] == 0.0  # 0.464 m


def test_ekf2_error_emulation_trails_a_dash_and_the_node_correction_leaves_a_residual():
    """sitl.estimation.Ekf2Error (configs/px4_ekf2/jmavsim_iris.yaml) on a synthetic dash: the reported
    position trails the true one by about the main gain x the speed, the reported velocity trails the true
    one while accelerating and reads high while braking, both settle at rest; the node's correction (the
    profile's model on the *reported* velocity) gives the truth back to centimetres, not exactly (on PX4 it
    leaves 2-5 cm through the stop)."""
    from px4_smc.estimate import StateEstimate
    from px4_smc.estimation.consistency import PositionErrorState, correct_position
    from px4_smc.offboard.profile import load_profile
    from sitl.estimation import Ekf2Error, load_ekf2_emulation

    emu_model = load_ekf2_emulation("jmavsim_iris")
    emu, node_model, st = Ekf2Error(emu_model), load_profile("jmavsim_iris").ekf_position_error, PositionErrorState()
    lag, verr, resid = [], [], []
    for k in range(1000):  # 10 s at 100 Hz: 1 s at rest, 1 s ramp to 4 m/s, 1 s at 4 m/s, 1 s ramp down, rest
        t = 0.01 * k
        v = 4.0 * (min(max(t - 1.0, 0.0), 1.0) - min(max(t - 3.0, 0.0), 1.0))
        p = (2.0 * min(max(t - 1.0, 0.0), 1.0) ** 2 + 4.0 * min(max(t - 2.0, 0.0), 1.0)
             + 4.0 * min(max(t - 3.0, 0.0), 1.0) - 2.0 * min(max(t - 3.0, 0.0), 1.0) ** 2)
        rep = emu.apply(StateEstimate(t=t, position=np.array([p, 0.0, -5.0]), velocity=np.array([v, 0.0, 0.0]),
                                      euler=np.zeros(3), rates=np.zeros(3)))
        back, st = correct_position(node_model, st, t, rep.position, rep.velocity)
        lag.append(p - rep.position[0])
        verr.append(v - rep.velocity[0])
        resid.append(back[0] - p)
        assert rep.position[1] == 0.0 and rep.velocity[1] == 0.0 and rep.velocity[2] == 0.0
    lag, verr, resid = map(np.asarray, (lag, verr, resid))
    assert lag[99] == 0.0 and 0.35 < lag[299] < 0.5  # ~ (0.126 - 0.043 x L_slow) x 4 m/s
    # EKF2's velocity behind the acceleration (0.19 m/s at its end), then reading high after the braking (it
    # trails by 1 rad/s: -0.19 m/s about 1 s after the stop; PX4 logged +0.1 to +0.16 m/s for seconds)
    assert verr[199] > 0.15 and np.min(verr[400:700]) < -0.15
    assert abs(verr[-1]) < 0.01 and abs(lag[-1]) < 0.05
    assert 0.005 < np.max(np.abs(resid)) < 0.1  # the node's model is not the emulation's inverse

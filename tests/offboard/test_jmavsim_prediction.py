"""The fake vehicle as a predictor of PX4 jMAVSim SITL: the step flown on the jMAVSim airframe, which reports
its state with EKF2's modelled position and velocity error in it, as responses to its true motion
(sitl.estimation.Ekf2Error, configs/px4_ekf2/jmavsim_iris.yaml), with the node's defaults (the profile's
correction and blend on), against the SITL campaign's medians.

The SITL figures are measured data (docs/px4-sitl.md, "Measured on PX4 SITL"): PX4 f2471861 jMAVSim iris,
lockstep, ``scripts/px4_sitl_campaign.py --flights 5 --band 0.02``, every ``fly`` default, fresh boot per
flight, flown 2026-12-22 11:03 - 11:13 UTC with the shipped gains (a1 1.4, the yaw reference's a4 2.6 with the
profile's yaw authority 5 and rate lead 0.3 s) and EKF2's horizontal and vertical error added back; medians of
5, Mp % / Ts s in a 2 % band, scored on the node's log (per flight x Ts 2.56-2.65 s, y 2.65-2.80 s, z
3.54-3.55 s, yaw 2.10-2.11 s; Mp x 0.69-0.93 %, y 0.58-0.72 %, yaw 0.18-0.36 %).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from campaign_script import load_campaign_script

SITL_JMAVSIM_2026_12_22 = {"x": (0.79, 2.61), "y": (0.59, 2.73), "z": (0.00, 3.54), "yaw": (0.24, 2.10)}
#: Issue 13's 15 % per axis, on Ts and on Mp (Mp with a floor of 0.05 points: z's is 0.00 on both). Measured:
#: x 0.71 % / 2.32 s, y 0.66 % / 2.50 s, z 0.00 % / 3.52 s, yaw 0.22 % / 2.10 s; before the airframe's command
#: delay (configs/px4_airframes/jmavsim_iris.yaml, motor.command_delay 8 ms) yaw read 0.00 % (89.94 deg from below,
#: where PX4 passes 90 deg by 0.16-0.32 deg), x 0.70 / 2.35, y 0.64 / 2.54, z 0.00 / 3.51. With the node's model
#: inverted on the true velocity as the report (sitl.estimation.Ekf2PositionError, the emulation before this one) the
#: fake read x 0.93 %, y 0.81 %: the node's correction undid it exactly and the reported velocity had no EKF2 error.
TS_REL, MP_REL, MP_FLOOR = 0.15, 0.15, 0.05


def test_fake_jmavsim_predicts_the_sitl_step(tmp_path):
    r = subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--airframe", "jmavsim_iris", "--json",
                        "--out", str(tmp_path), "--vehicle-log", str(tmp_path / "veh")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["extras"]["reason"] == "completed"
    got = load_campaign_script().rescore(next(tmp_path.glob("*node*.ulg")), 0.02)
    for ax, (mp_sitl, ts_sitl) in SITL_JMAVSIM_2026_12_22.items():
        mp, ts = got[ax]["overshoot_pct"], got[ax]["settling_time_s"]
        assert ts is not None, f"{ax}: never settles in 2 %"
        assert ts == pytest.approx(ts_sitl, rel=TS_REL), (ax, ts, ts_sitl)
        assert (mp or 0.0) == pytest.approx(mp_sitl, rel=MP_REL, abs=MP_FLOOR), (ax, mp, mp_sitl)
    # the overshoot the estimate shows is EKF2's: the emulation puts it where PX4's is (0.00 % without it)
    assert got["x"]["overshoot_pct"] > 0.4 and got["y"]["overshoot_pct"] > 0.4

    # the fake's own log beside the node's, as PX4's px4.ulg (scripts/compare_fake_sitl_step.py): EKF2's
    # velocity reads high for seconds after the stop, as PX4's did (+0.08 to +0.16 m/s at 17.5-19 s, mean of
    # the five flights; the fake +0.08 to +0.11), and its position trails the dash by about 0.4 m (PX4 0.46)
    import importlib.util
    from pathlib import Path

    import numpy as np

    path = Path(__file__).resolve().parents[2] / "scripts" / "compare_fake_sitl_step.py"
    spec = importlib.util.spec_from_file_location("compare_fake_sitl_step", path)
    cmp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cmp)
    f = cmp._load(next(tmp_path.glob("*node*.ulg")), next((tmp_path / "veh").glob("*.ulg")))
    t = f["t"]
    for ax in "xy":
        verr = np.interp([17.5, 18.0, 18.5, 19.0], t, f["est"]["v" + ax] - f["true_v" + ax])
        assert np.all((verr > 0.05) & (verr < 0.2)), (ax, verr)
        lag = np.interp(16.5, t, f["true_" + ax] - f["est"][ax])
        assert 0.3 < lag < 0.55, (ax, lag)

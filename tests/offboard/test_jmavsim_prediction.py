"""The fake vehicle as a predictor of PX4 jMAVSim SITL: the step flown on the jMAVSim airframe, which reports
EKF2's modelled position error as PX4 does (sitl.estimation.Ekf2PositionError), with the node's defaults
(the profile's correction and blend on), against the SITL campaign's medians.

The SITL figures are measured data (docs/px4-sitl.md, "Measured on PX4 SITL"): PX4 f2471861 jMAVSim iris,
lockstep, ``scripts/px4_sitl_campaign.py --flights 5 --band 0.02``, every ``fly`` default, fresh boot per
flight, flown 2026-12-22 04:33 - 04:47 UTC with the shipped gains (a1 1.4) and EKF2's horizontal and vertical
error added back; medians of 5, Mp % / Ts s in a 2 % band, scored on the node's log (per flight x Ts
2.47-2.73 s, y 2.62-2.84 s, z 3.55-3.56 s, Mp x 0.65-0.81 %, y 0.47-0.71 %).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from campaign_script import load_campaign_script

SITL_JMAVSIM_2026_12_22 = {"x": (0.75, 2.67), "y": (0.59, 2.69), "z": (0.00, 3.55), "yaw": (1.85, 2.43)}
#: Issue 13's 15 % on Ts. Mp: 0.3 percentage points (the fake's x / y overshoot is 0.93 / 0.81 %, 0.18 / 0.22
#: points above the SITL's: EKF2's error is a 2.5 cm-RMS model of it; without it the fake read 0.00 %).
TS_REL, MP_ABS = 0.15, 0.3


def test_fake_jmavsim_predicts_the_sitl_step(tmp_path):
    r = subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--airframe", "jmavsim_iris", "--json",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["extras"]["reason"] == "completed"
    got = load_campaign_script().rescore(next(tmp_path.glob("*node*.ulg")), 0.02)
    for ax, (mp_sitl, ts_sitl) in SITL_JMAVSIM_2026_12_22.items():
        mp, ts = got[ax]["overshoot_pct"], got[ax]["settling_time_s"]
        assert ts is not None, f"{ax}: never settles in 2 %"
        assert ts == pytest.approx(ts_sitl, rel=TS_REL), (ax, ts, ts_sitl)
        assert (mp or 0.0) == pytest.approx(mp_sitl, abs=MP_ABS), (ax, mp, mp_sitl)
    # the overshoot the estimate shows is EKF2's: the emulation puts it where PX4's is (0.00 % without it)
    assert got["x"]["overshoot_pct"] > 0.4 and got["y"]["overshoot_pct"] > 0.4

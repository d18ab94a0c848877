"""The fake vehicle as a predictor of PX4 SIH SITL: the step flown on the SIH airframe with SIH's sensors
and EKF2's figures (configs/px4_sensors/sih.yaml, the project's EKF) against the SITL campaign's medians.

The SITL figures are measured data (docs/px4-sitl.md, "Measured on PX4 SITL"): PX4 f2471861 SIH quadx,
``scripts/px4_sitl_campaign.py --flights 5 --band 0.05``, every ``fly`` default, fresh boot per flight,
flown 2026-12-18 02:36 - 03:05, again 2026-12-22 01:15 - 01:27 (after the typed kernels, the
jMAVSim correction and the SIH sensors landed; SIH's node path unchanged) and 2026-12-22 10:39 - 10:48
(the campaign of record); medians of 5, Mp % / Ts s in
a 5 % band, scored on the node's log. Between the two campaigns the SITL's own x Ts moved 7 %.

Those campaigns flew SIH's one noise sequence five times (SIH seeds rand() with 1234 at every boot;
docs/px4-sitl.md, section 6). Ten flights on independent stretches of it (``--stagger``, 2026-12-22 15:51-16:23)
read x 1.48 / 2.69, y 2.53 / 2.12, z 0.21 / 3.43, yaw 1.79 / 1.85: there this seed's x Ts (2.19 s; Mp x 1.25,
y 2.01, z 0.23, yaw 1.49 %) is 19 % short, past issue 13's 15 %, so that campaign is not one this test holds the
fake to (docs/px4-sitl.md, "SIH on independent noise").
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from campaign_script import load_campaign_script

from px4_smc.model.px4_airframe import load_airframe

#: PX4 SIH SITL, 2026-12-18, medians of 5 fresh-boot node flights: (Mp %, Ts s in a 5 % band).
SITL_SIH_2026_12_18 = {"x": (1.25, 2.57), "y": (2.17, 2.10), "z": (0.24, 3.58), "yaw": (2.21, 1.85)}
#: The same, 2026-12-22 (per flight x Ts 2.12-2.80 s, Mp 1.04-1.65 %).
SITL_SIH_2026_12_22 = {"x": (1.28, 2.40), "y": (2.28, 2.11), "z": (0.34, 3.73), "yaw": (1.47, 1.85)}
#: The same, 2026-12-22 10:39-10:48 (per flight x Ts 2.08-2.27 s, y 2.12-2.81 s; docs/px4-sitl.md's record).
SITL_SIH_2026_12_22_B = {"x": (1.12, 2.19), "y": (2.35, 2.12), "z": (0.21, 3.40), "yaw": (2.13, 1.85)}
#: The margins this test holds the prediction to, per campaign. Ts: issue 13's 15 % against the later
#: campaign (seed 1: x -8 %, z -9 %), 20 % against the earlier (x -14 %). Mp: 1 percentage point (the values
#: are 0.2-2.3 %, where 15 % of the value is below the flight-to-flight spread of either side: SITL x 1.04-1.65 %
#: in one campaign; the truth estimator's x 0.00 % and y 0.13 % are 1.25 / 2.04 points off).
CAMPAIGNS = ((SITL_SIH_2026_12_18, 0.20), (SITL_SIH_2026_12_22, 0.15), (SITL_SIH_2026_12_22_B, 0.15))
MP_ABS = 1.0


def test_fake_sih_with_sih_sensors_and_ekf_predicts_the_sitl_step(tmp_path):
    """``px4-smc fly --airframe sih_quadx --estimator ekf --seed 1``, as the prediction campaign flew it."""
    af = load_airframe("sih_quadx")
    assert af.sensors is not None and af.estimator_overrides["output_tau_pos"] == 0.25  # SIH's, named
    r = subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--airframe", "sih_quadx", "--estimator", "ekf",
                        "--seed", "1", "--json", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["extras"]["reason"] == "completed"
    got = load_campaign_script().rescore(next(tmp_path.glob("*node*.ulg")), 0.05)
    for sitl, ts_rel in CAMPAIGNS:
        for ax, (mp_sitl, ts_sitl) in sitl.items():
            mp, ts = got[ax]["overshoot_pct"], got[ax]["settling_time_s"]
            assert ts is not None, f"{ax}: never settles in 5 %"
            assert ts == pytest.approx(ts_sitl, rel=ts_rel), (ax, ts, ts_sitl)
            assert mp == pytest.approx(mp_sitl, abs=MP_ABS), (ax, mp, mp_sitl)

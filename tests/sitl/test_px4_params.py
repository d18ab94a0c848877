"""sitl.px4_params: the Table 5 / Table 3 -> PX4 SIH parameter mapping and its command line."""

from __future__ import annotations

import math

from sitl.px4_params import main, sih_params


def test_mapping_is_table5_in_sih_terms(cfg):
    p = sih_params(cfg, v_ref=2.0)
    v = cfg.vehicle
    assert (p["SIH_MASS"], p["SIH_IXX"], p["SIH_IYY"], p["SIH_IZZ"]) == (v.mass, v.Jx, v.Jy, v.Jz)
    assert p["SIH_L_ROLL"] == p["SIH_L_PITCH"] == v.arm_length / math.sqrt(2)  # quad X: arm at 45 deg
    # the secant of K1 v|v| at 2 m/s: linear drag that is equal there
    assert math.isclose(p["SIH_KDV"] * 2.0, v.K1 * 2.0 * 2.0)
    # eq. (5): 4 Tmax (tau_T - 1) = m g, so the hover throttle is m g / (4 Tmax) = 0.4905 for Table 5
    assert math.isclose(p["MPC_THR_HOVER"], 0.8 * cfg.home.gravity / 16.0)


def test_dry_run_prints_every_parameter(capsys):
    assert main(["--dry-run"]) == 0
    out = capsys.readouterr().out
    assert {line.split()[0] for line in out.splitlines()} >= {"SIH_MASS", "SIH_T_MAX", "MPC_THR_HOVER"}


def test_bad_input_is_one_line_and_exit_2(capsys):
    assert main(["--dry-run", "--set", "vehicle.mass=abc"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "vehicle.mass" in err and "Traceback" not in err
    assert main(["--connect", "bogus://x"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bogus" in err

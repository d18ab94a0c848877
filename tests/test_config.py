"""Configuration loading: the shipped tables, overrides, and one-line errors with exit 2."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from px4_smc.cli import main
from px4_smc.config import CONFIG_DIR, ConfigError, load_config

GOOD_VEHICLE = (CONFIG_DIR / "vehicle.yaml").read_text()


def test_shipped_tables_have_the_paper_values(cfg):
    v, s, m, h = cfg.vehicle, cfg.sensors, cfg.magnetic_field, cfg.home
    assert (v.mass, v.arm_length, v.Jx, v.Jy, v.Jz, v.K1, v.K2) == (0.8, 0.165, 0.005, 0.005, 0.009, 0.01, 0.0)
    assert (v.T_max, v.Q_max, v.pwm_max, v.pwm_min) == (4.0, 0.05, 2000.0, 1000.0)
    assert (s.gps_interval, s.gps_delay, s.gps_start) == (0.05, 0.3, 0.01)
    assert (s.accel_noise, s.gyro_noise, s.mag_noise, s.baro_noise) == (0.05, 0.01, 0.005, 0.1)
    assert (m.north, m.east, m.down, m.inclination, m.declination) == (0.4487, 0.01669, 0.89353, 63.33588, 2.13)
    assert (h.lat, h.lon, h.alt, h.gravity) == (55.753395, 37.625427, 155.0, 9.81)
    w = cfg.wind
    assert (w.north, w.east, w.down, w.north_dev, w.east_dev, w.down_dev) == (0, 0, 0, 0, 0, 0)
    # Table 2 is self-consistent: inclination = atan(D / H)
    assert math.degrees(math.atan2(m.down, math.hypot(m.north, m.east))) == pytest.approx(m.inclination, abs=0.05)


def test_set_overrides_one_key():
    cfg = load_config(sets=["vehicle.mass=1.0", "simulation.estimator=ekf"])
    assert cfg.vehicle.mass == 1.0 and cfg.vehicle.Jx == 0.005
    assert cfg.simulation.estimator == "ekf"


def test_config_file_override(tmp_path):
    p = tmp_path / "v.yaml"
    p.write_text(GOOD_VEHICLE.replace("mass: 0.8", "mass: 1.25"))
    assert load_config(files={"vehicle": p}).vehicle.mass == 1.25


def test_config_show_json(capsys):
    assert main(["config", "show", "--json", "--set", "vehicle.mass=0.9"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["vehicle"]["mass"] == 0.9 and data["home"]["lat"] == 55.753395


BAD_VEHICLES = {
    "negative_mass": (GOOD_VEHICLE.replace("mass: 0.8", "mass: -0.8"), "vehicle.mass", "> 0"),
    "zero_inertia": (GOOD_VEHICLE.replace("Jx: 0.005", "Jx: 0"), "vehicle.Jx", "> 0"),
    "nan": (GOOD_VEHICLE.replace("K1: 0.01", "K1: .nan"), "vehicle.K1", "finite"),
    "inf": (GOOD_VEHICLE.replace("T_max: 4.0", "T_max: .inf"), "vehicle.T_max", "finite"),
    "string": (GOOD_VEHICLE.replace("Jz: 0.009", "Jz: heavy"), "vehicle.Jz", "number"),
    "bool": (GOOD_VEHICLE.replace("Jz: 0.009", "Jz: true"), "vehicle.Jz", "number"),
    "unknown_key": (GOOD_VEHICLE + "wingspan: 1.0\n", "vehicle.wingspan", "known key"),
    "missing_key": (GOOD_VEHICLE.replace("Q_max: 0.05", ""), "vehicle.Q_max", "required"),
    "list_not_mapping": ("- 1\n- 2\n", "vehicle", "mapping"),
    "bad_yaml": ("mass: [0.8\n", "line", "valid YAML"),
    "pwm_order": (GOOD_VEHICLE.replace("pwm_min: 1000.0", "pwm_min: 2500.0"), "vehicle.pwm_max", "greater"),
    "nested_garbage": (GOOD_VEHICLE.replace("mass: 0.8", "mass: {a: 1}"), "vehicle.mass", "number"),
    "alias_bomb": ("a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a]\n"
                   "c: &c [*b, *b, *b, *b, *b, *b, *b, *b]\nd: [*c, *c, *c, *c, *c, *c, *c, *c]\n",
                   "vehicle.a", "known key"),
    "python_tag": ("mass: !!python/object/apply:os.system ['true']\n", "line", "valid YAML"),
}


@pytest.mark.parametrize("name", sorted(BAD_VEHICLES))
def test_bad_vehicle_file_one_line_exit_2(tmp_path, capsys, name):
    text, key, words = BAD_VEHICLES[name]
    p = tmp_path / f"{name}.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(files={"vehicle": p})
    assert str(p) in str(err.value) and key in str(err.value) and words in str(err.value)
    rc = main(["config", "show", "--config", f"vehicle={p}"])
    out = capsys.readouterr()
    assert rc == 2
    assert out.out == ""
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and str(p) in lines[0] and "Traceback" not in out.err


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "vehicle.mass"], "key=value"),
        (["--set", "nosuch.key=1"], "section"),
        (["--set", "sensors.gyro_noise=-0.01"], ">= 0"),
        (["--set", "simulation.estimator=kalman"], "one of truth, ekf"),
        (["--config", "vehicle=/nonexistent/v.yaml"], "existing file"),
        (["--config", "nosuch=/tmp/x.yaml"], "section"),
    ],
)
def test_bad_command_line_overrides(capsys, args, words):
    rc = main(["config", "show", *args])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and len(err.strip().splitlines()) == 1


def test_console_script_exit_code_and_no_traceback(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(GOOD_VEHICLE.replace("mass: 0.8", "mass: -1"))
    r = subprocess.run([sys.executable, "-m", "px4_smc.cli", "config", "show", "--config", f"vehicle={p}"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "vehicle.mass" in r.stderr


def test_every_subcommand_has_help():
    from px4_smc.cli import _build_parser

    parser = _build_parser()
    subs = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"][0]
    for name in subs.choices:
        r = subprocess.run([sys.executable, "-m", "px4_smc.cli", name, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage:" in r.stdout, name

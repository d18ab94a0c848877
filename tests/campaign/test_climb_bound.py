"""scripts/campaign_climb_bound.py: each sampled plant's minimum-time climb, against the closed form."""

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from px4_smc.campaign.spec import spec_from_mapping
from px4_smc.config import load_config

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "campaign_climb_bound.py"

#: Two samples of a plant 25 % heavier with 10 % less thrust and no drag (drag x0: K1 = K2 = 0).
SPEC = {"name": "corner", "samples": 2, "seed": 3, "scenarios": ["step"], "controllers": ["smc"],
        "estimator": "truth", "parameters": {"mass": 1.25, "thrust": 0.9, "drag": 0.0},
        "targets": {"z": {"settling_time_s": 3.2}}}


def _script():
    spec = importlib.util.spec_from_file_location("campaign_climb_bound", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def closed_form_climb(thrust_n: float, mass: float, g: float, h: float, band: float = 0.02) -> float:
    """Full thrust ``thrust_n`` (N) up, then none, the apex at ``h`` (m): when the altitude first reaches
    ``(1 - band) h`` (s). Without drag the two phases are constant accelerations."""
    a_up = thrust_n / mass - g
    v_s = math.sqrt(2.0 * h / (1.0 / a_up + 1.0 / g))  # v^2/(2 a_up) + v^2/(2 g) = h
    t_s, z_s = v_s / a_up, v_s ** 2 / (2.0 * a_up)
    # z_s + v_s tau - g tau^2 / 2 = (1 - band) h, the earlier root
    c = (1.0 - band) * h - z_s
    return t_s + (v_s - math.sqrt(v_s ** 2 - 2.0 * g * c)) / g


@pytest.fixture(scope="module")
def bound():
    return _script().plant_climb_bound(load_config(), spec_from_mapping(SPEC, "corner.yaml"), 0, 20.0)


def test_bound_of_a_sampled_plant_is_the_closed_form_climb(bound):
    cfg = load_config()
    v = cfg.vehicle
    # eq. (5) at tau_T = 2 (the collective's top): 4 T_max
    want = closed_form_climb(4.0 * v.T_max * 0.9, v.mass * 1.25, cfg.home.gravity, 20.0)
    assert bound == pytest.approx(want, abs=3e-3)  # the bisection's and the 1 ms step's resolution


def test_the_table_counts_samples_out_of_reach(bound, tmp_path):
    spec = spec_from_mapping(SPEC, "corner.yaml")
    (tmp_path / "spec.json").write_text(json.dumps(spec.to_json()))
    rows = ["sample,seed,scenario,controller,diverged,targets_met,z_settling_time_s",
            f"0,1,step,smc,False,False,{1.25 * bound!r}", "0,1,step,pid-position,False,False,"]
    (tmp_path / "flights.csv").write_text("\n".join(rows) + "\n")
    r = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    # a 20 m climb on this plant takes longer than the 3.2 s target
    assert bound > 3.2
    assert "samples no controller can meet z on (bound > target): 1" in r.stdout
    assert "| smc | 1.250 / 1.250 / 1.250 |" in r.stdout
    assert "| pid-position | inf / inf / inf | nan | 1 of 1 |" in r.stdout  # never settled: inf


def test_bad_folder_is_one_line_and_exit_2(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "nowhere")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "spec.json" in r.stderr

"""Campaigns: spec validation, common random numbers, executors that agree, resume after kill -9, the summary."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from px4_smc.campaign import runner
from px4_smc.campaign.flight import draw_sample, fly_sample, meets_targets
from px4_smc.campaign.spec import load_spec, spec_from_mapping
from px4_smc.campaign.summary import percentiles, spearman, summarise, wilson_interval
from px4_smc.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]

#: A small campaign: 4 samples of the step scenario cut at 24 s (z at 5 s, x/y at 15 s), two controllers.
SMALL = {"name": "small", "samples": 4, "seed": 5, "scenarios": ["step"], "duration": 24.0,
         "controllers": ["smc", "pid-position"], "estimator": "ekf-like",
         "parameters": {"mass": {"uniform": [0.9, 1.1]}, "wind_speed": {"uniform": [0.0, 4.0]},
                        "wind_direction": {"uniform": [0, 360]}, "gust": 0.5, "noise": {"choice": [1, 2]}},
         "targets": {"x": {"overshoot_pct": 4.5, "settling_time_s": 2.4}, "z": {"overshoot_pct": 3.1}}}


@pytest.fixture(scope="module")
def small():
    return spec_from_mapping(SMALL, "small.yaml")


@pytest.fixture(scope="module")
def small_rows(small, tmp_path_factory):
    return runner.run_campaign(small, tmp_path_factory.mktemp("serial"), "serial").rows


@pytest.mark.parametrize("change,key", [
    ({"samples": 0}, "samples"),
    ({"controllers": ["smc", "lqr"]}, "controllers[1].controller"),
    ({"parameters": {"mass": {"uniform": [1.2, 0.8]}}}, "parameters.mass.uniform"),
    ({"parameters": {"mass": {"normal": [1.0, 0.3]}}}, "parameters.mass"),  # mean - 5 std < 0
    ({"parameters": {"gps_delay": 0.1}}, "parameters.gps_delay"),  # only the EKF has a GPS
    ({"parameters": {"speed": 1.0}}, "parameters.speed"),
    ({"estimator": "kalman"}, "estimator"),
    ({"airframe": "sih_quadx"}, "controllers"),  # PX4's inner loop flies the SMC only
    ({"targets": {"x": {"rise_time_s": 1.0}}}, "targets.x"),
    ({"colour": "red"}, "colour"),
])
def test_bad_spec_names_its_key(change, key):
    with pytest.raises(ConfigError) as exc:
        spec_from_mapping({**SMALL, **change}, "bad.yaml")
    assert str(exc.value).startswith(f"bad.yaml: {key}:") and "\n" not in str(exc.value)


def test_cli_bad_spec_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: b\nsamples: 3\ncontrollers: [smc]\nparameters: {mass: {uniform: [1, 0.5]}}\n")
    p = subprocess.run([sys.executable, "-m", "px4_smc.cli", "campaign", str(bad), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "parameters.mass.uniform" in p.stderr
    assert not (tmp_path / "o").exists()  # nothing written


def test_shipped_specs_load():
    for name in ("robustness", "paper", "px4"):
        s = load_spec(name)
        assert s.samples >= 50 and s.controllers
    assert load_spec("robustness", samples=7).samples == 7


def test_samples_are_common_to_every_controller_and_independent_of_order(small, small_rows):
    by_sample = {}
    for r in small_rows:
        by_sample.setdefault(r["sample"], []).append(r)
    assert sorted(by_sample) == [0, 1, 2, 3]
    for i, rs in by_sample.items():
        assert {r["controller"] for r in rs} == {"smc", "pid-position"}
        pars = [{k: v for k, v in r.items() if k.startswith("p_")} | {"seed": r["seed"]} for r in rs]
        assert pars[0] == pars[1] == {f"p_{k}": v for k, v in draw_sample(small, i).values} | {
            "seed": draw_sample(small, i).seed}
    # a parameter's stream is its own: adding one to the spec leaves the others' draws as they were
    more = spec_from_mapping({**SMALL, "parameters": {**SMALL["parameters"], "inertia": {"uniform": [0.8, 1.2]}}})
    a, b = dict(draw_sample(small, 2).values), dict(draw_sample(more, 2).values)
    assert all(a[k] == b[k] for k in a) and "inertia" in b
    assert draw_sample(small, 3) == draw_sample(small, 3)
    assert len({draw_sample(small, i).values for i in range(4)}) == 4


def test_sample_distributions_fall_where_the_spec_says(small):
    big = spec_from_mapping({**SMALL, "samples": 2000, "parameters": {
        "mass": {"uniform": [0.9, 1.1]}, "drag": {"lognormal": [1.0, 0.3]}, "noise": {"choice": [1, 2]}}})
    d = np.array([[v for _, v in draw_sample(big, i).values] for i in range(2000)])
    mass, drag, noise = d[:, 0], d[:, 1], d[:, 2]
    assert mass.min() >= 0.9 and mass.max() <= 1.1 and abs(mass.mean() - 1.0) < 0.005
    assert abs(np.median(np.log(drag))) < 0.03 and abs(np.std(np.log(drag)) - 0.3) < 0.02
    assert set(noise) == {1.0, 2.0} and abs(np.mean(noise == 2.0) - 0.5) < 0.05


def test_a_row_is_the_flight_simulate_would_score(small, small_rows):
    """The rollout flight of a sample, re-flown by hand, gives the row's metrics."""
    row = [r for r in small_rows if r["sample"] == 1 and r["controller"] == "smc"][0]
    again = fly_sample(small, 1, "step", ("smc",))[0]
    assert again == row
    assert row["x_settling_time_s"] is None or row["x_settling_time_s"] > 0
    assert math.isfinite(row["z_iae"])


def test_local_processes_and_serial_agree_bit_for_bit(small, small_rows, tmp_path):
    rows = runner.run_campaign(small, tmp_path, "local:2").rows
    assert json.dumps(rows) == json.dumps(small_rows)


def test_resume_after_a_torn_journal_flies_only_what_is_missing(small, small_rows, tmp_path):
    full = runner.run_campaign(small, tmp_path / "a", "serial")
    journal = tmp_path / "a" / runner.JOURNAL
    lines = journal.read_bytes().splitlines(keepends=True)
    assert len(lines) == 8
    journal.write_bytes(b"".join(lines[:5]) + lines[5][:17])  # killed in the middle of line 6
    again = runner.run_campaign(small, tmp_path / "a", "serial", resume=True)
    assert again.flown == 3  # lines 6, 7, 8: nothing flown twice, nothing lost
    assert json.dumps(again.rows) == json.dumps(full.rows) == json.dumps(small_rows)
    assert len(journal.read_bytes().splitlines()) == 8
    with pytest.raises(ConfigError, match="--resume"):
        runner.run_campaign(small, tmp_path / "a", "serial")  # no silent overwrite
    other = spec_from_mapping({**SMALL, "seed": 6})
    with pytest.raises(ConfigError, match="seed"):
        runner.run_campaign(other, tmp_path / "a", "serial", resume=True)


def test_percentiles_are_order_statistics_and_never_counts_as_worst():
    v = [5.0, 1.0, 3.0, 2.0, 4.0, math.inf, 6.0, 7.0, 8.0, 9.0]
    p = percentiles(v)
    assert p == {"p5": 1.0, "p50": 5.0, "p95": math.inf}  # sorted 1..9, inf: ceil(0.95 * 10) = 10th = inf


def test_spearman_and_wilson_by_hand():
    assert spearman([1, 2, 3, 4, 5], [5, 6, 7, 8, 7]) == pytest.approx(0.8207826816681233)  # ties: ranks 1 2 3.5 5 3.5
    assert spearman([1, 2, 3], [math.inf, 2, 1]) == pytest.approx(-1.0)
    assert math.isnan(spearman([1, 1, 1], [1, 2, 3]))
    lo, hi = wilson_interval(95, 100)
    assert lo == pytest.approx(0.8882, abs=1e-4) and hi == pytest.approx(0.9785, abs=1e-4)


def test_targets_and_summary_counted_by_hand(small, small_rows):
    s = summarise(small_rows, small, 1.0)
    for label in ("smc", "pid-position"):
        mine = [r for r in small_rows if r["controller"] == label]
        met = [r["x_overshoot_pct"] <= 4.5 and r["x_settling_time_s"] is not None and r["x_settling_time_s"] <= 2.4
               and r["z_overshoot_pct"] <= 3.1 and not r["diverged"] for r in mine]
        assert [r["targets_met"] for r in mine] == met
        c = s["controllers"][label]
        assert c["targets_met_share"] == sum(met) / 4
        ts = sorted(math.inf if r["x_settling_time_s"] is None else r["x_settling_time_s"] for r in mine)
        assert c["axes"]["x"]["settling_time_s"] == {"p5": ts[0], "p50": ts[1], "p95": ts[3]}
    assert set(s["controllers"]["smc"]["scenarios"]["step"]["sensitivity"]["x"]["overshoot_pct"]) == {
        "mass", "wind_speed", "wind_direction", "noise"}  # gust is fixed: not a sensitivity
    assert meets_targets(small, {"axes": {}}, False) is None


def test_cli_json_summary_schema(tmp_path):
    spec = tmp_path / "tiny.yaml"
    spec.write_text("name: tiny\nsamples: 2\nseed: 1\nduration: 20\ncontrollers: [smc, pid-rate]\n"
                    "parameters: {mass: {uniform: [0.9, 1.1]}}\ntargets: {z: {overshoot_pct: 3.1}}\n")
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "px4_smc.cli", "campaign", str(spec), "--out", str(out), "--json",
                        "--executor", "serial", "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert {"campaign", "samples", "flights", "wall_time_s", "controllers"} <= set(s)
    assert s["flights"] == 4 and s["samples"] == 2
    c = s["controllers"]["pid-rate"]
    assert {"targets_met_share", "diverged_share", "axes"} <= set(c)
    assert set(c["axes"]["z"]["overshoot_pct"]) == {"p5", "p50", "p95"}
    for f in ("flights.csv", "summary.md", "summary.json", "spec.json", "flights.jsonl",
              "figures/step_distributions.png"):
        assert (out / f).exists(), f
    header = (out / "flights.csv").read_text().splitlines()[0].split(",")
    assert header[:7] == ["sample", "seed", "scenario", "controller", "diverged", "targets_met", "p_mass"]


def test_dask_cluster_gives_the_same_rows(small, small_rows, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        addr = cluster.scheduler_address.replace("tcp://", "dask://")
        run = runner.run_campaign(small, tmp_path, addr)
    assert run.executor.startswith("dask:") and json.dumps(run.rows) == json.dumps(small_rows)


def test_a_wider_settling_band_settles_no_later(small):
    """The same flight scored in a 5 % band: every Ts <= its 2 % Ts, the other metrics unchanged."""
    wide = spec_from_mapping({**SMALL, "settling_band": 0.05})
    a, b = fly_sample(small, 0, "step", ("smc",))[0], fly_sample(wide, 0, "step", ("smc",))[0]
    for ax in ("x", "y", "z"):
        ts2 = math.inf if a[f"{ax}_settling_time_s"] is None else a[f"{ax}_settling_time_s"]
        assert b[f"{ax}_settling_time_s"] <= ts2
        assert b[f"{ax}_overshoot_pct"] == a[f"{ax}_overshoot_pct"]
    with pytest.raises(ConfigError, match="settling_band"):
        spec_from_mapping({**SMALL, "settling_band": 2.0})


def test_an_axis_whose_step_comes_after_the_record_has_no_metrics(small_rows):
    """SMALL ends at 24 s, before the yaw step at 40 s: no yaw columns (not a 'never settled')."""
    assert all(not k.startswith("yaw_") for r in small_rows for k in r)
    assert all("x_settling_time_s" in r for r in small_rows)


def test_ekf_flights_on_the_compiled_rollout_equal_simulate(monkeypatch):
    """estimator: ekf flies the compiled rollout with the sensors and the EKF; the same sample through
    simulate (what a machine without numba flies) gives the same metrics (rounding apart)."""
    from px4_smc.campaign import flight
    from px4_smc.tuning import rollout

    if not rollout.numba_available():
        pytest.skip("numba not installed")
    spec = spec_from_mapping({**SMALL, "estimator": "ekf", "duration": 18.0, "controllers": ["smc"],
                              "parameters": {**SMALL["parameters"], "gps_delay": {"uniform": [0.1, 0.3]}}},
                             "ekf.yaml")
    fast = flight.fly_sample(spec, 1, "step")
    monkeypatch.setattr(rollout, "numba_available", lambda: False)
    slow = flight.fly_sample(spec, 1, "step")
    (a,), (b,) = fast, slow
    assert set(a) <= set(b) and set(b) - set(a) == {"tau_total_variation_per_s", "tilt_cmd_total_variation_deg_s",
                                                    "time_at_limit_share"}
    assert a["targets_met"] == b["targets_met"] and a["diverged"] == b["diverged"]
    for k, v in a.items():
        if isinstance(v, float) and math.isfinite(v):
            assert v == pytest.approx(b[k], rel=1e-6, abs=1e-9), k
        else:
            assert v == b[k], k

"""The reproduce report: a short run (step scenario only) as CI's version of `px4-smc reproduce`."""

import json
import math

import pytest

from px4_smc.report import PAPER_TABLE10, min_time_climb, min_time_yaw, reproduce


def test_min_time_climb_is_above_table10_z(cfg):
    """Full thrust then motors off: the physical bound on a 20 m climb (DESIGN.md: about 2.55 s)."""
    t = min_time_climb(cfg)
    assert 2.50 < t < 2.60
    assert t > PAPER_TABLE10["z"]["smc"][1]  # Table 10's 2.4962 s is below what the vehicle can do


def test_min_time_yaw_matches_bang_bang_closed_form(cfg):
    """tau_Y = +-0.1 gives r-dot = +-4 Qmax 0.1 / Jz (K2 = 0): switch at half way, stop at 90 deg.

    First entry into the 2 % band: the full manoeuvre 2 sqrt(theta / a) less the time to
    cover the last 2 % while braking, sqrt(2 * 0.02 theta / a).
    """
    v = cfg.vehicle
    a = 4 * v.Q_max * 0.1 / v.Jz
    theta = math.pi / 2
    expect = 2 * math.sqrt(theta / a) - math.sqrt(2 * 0.02 * theta / a)
    t = min_time_yaw(cfg)
    assert abs(t - expect) < 2e-3  # 1 ms steps
    assert t > PAPER_TABLE10["yaw"]["smc"][1]  # Table 10's 1.437 s is below it too


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, reproduce(out, estimator="truth", quick=True, workers=2)


def test_quick_reproduce_writes_report_with_table10_beside_ours(quick):
    out, summary = quick
    text = (out / "report.md").read_text()
    assert "## Table 10" in text and "paper's Table 10" in text
    assert "4.504" in text and "2.224" in text  # the paper's SMC x row, printed beside ours
    flown = [r for r in summary["results"] if not r.get("missing")]
    assert {r["controller"] for r in flown} == {"smc", "pid-position", "pid-rate", "asmc"}
    # the adaptive SMC (not in the paper) has its own rows in Table 10, without a paper row or ratio
    assert "| asmc | ours, tuned |" in text and "| asmc | paper's Table 10 |" not in text
    smc = next(r for r in flown if r["controller"] == "smc" and r["gains"] == "paper")
    # Table 7 on the true state: x Ts about 4.1 s (DESIGN.md), shown with its ratio to the paper's 2.224 s
    assert 3.6 < smc["axes"]["x"]["settling_time_s"] < 4.6
    assert f"({smc['axes']['x']['settling_time_s'] / 2.224:.2f}x)" in text
    for r in flown:
        assert 10_000 < (out / r["figure"]).stat().st_size < 400_000  # one modest PNG per scenario and gains
    assert {r["figure"] for r in flown} == {"step_tuned.png", "step_paper.png"}
    json.loads((out / "results.json").read_text())
    assert "## The paper's claims" in text and ("holds" in text)


def test_report_beside_its_folder_links_the_figures_inside_it(quick):
    """reproduce --out docs/results writes docs/results.md whose links resolve to docs/results/*.png."""
    import re

    out, summary = quick
    beside = out.parent / f"{out.name}.md"
    links = re.findall(r"\]\(([^)]+\.png)\)", beside.read_text())
    assert links and all(link.startswith(f"{out.name}/") for link in links)
    assert all((out.parent / link).is_file() for link in links)
    assert beside.read_text() == (out / "report.md").read_text().replace("](step_", f"]({out.name}/step_")
    assert "_series" not in json.dumps(summary)


def test_quick_report_says_which_claims_cannot_be_checked(quick):
    """The step-only run checks the 3.1.1 claims (rise time, integrals) and says why the others cannot be."""
    out, summary = quick
    text = (out / "report.md").read_text()
    claims = text.split("## The paper's claims", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in claims.splitlines() if line.startswith("| ") and ("(3." in line or "(2." in line)]
    assert any("rise time longer" in r and "x and y" in r for r in rows)
    assert any("IAE, ITAE, ISE and ITSE in z and yaw" in r for r in rows)
    for claim in ("Ramps", "Flower: PID-rate lags", "torque_yaw", "Crosswind: the observers"):
        row = next(r for r in rows if claim in r)
        assert row.rstrip(" |").endswith("(reproduce without --quick)"), row
    assert all(r.split("|")[-2].strip().startswith(("holds", "does not hold", "cannot be checked")) for r in rows)


def test_pso_claims_from_a_history():
    from px4_smc.report import _pso_claims

    best = [100.0, 150.0, 190.0, 196.0, 199.0] + [200.0] * 20
    mean = [50.0, 60.0, 55.0] + [70.0] * 22
    rows = _pso_claims({"smc_tuned": {"best": best, "mean": mean}})
    conv, mono = rows
    assert conv[2] is True and "95 % of the gain at iteration 3, 99 % at 4" in conv[1]
    assert mono[2] is True and "falls in 1 of 24 iterations" in mono[1]
    late = _pso_claims({"x": {"best": [0.0] * 40 + [1.0], "mean": []}})
    assert late[0][2] is False  # 95 % of the gain only at iteration 40
    assert _pso_claims({})[0][2].startswith("cannot be checked")


def test_yaw_observer_claim_says_why_the_samplewise_time_is_the_run_length():
    from px4_smc.report import _yaw_observer_claim

    ex = {"dob_d_r_convergence_s": 19.985, "dob_d_r_mean_convergence_s": 0.77, "dob_d_r_noise_std": 0.031,
          "dob_d_r_bias": 0.0001, "dob_d_r_truth": 1.0}
    claim, ours, verdict = _yaw_observer_claim(ex)
    assert verdict is True and "k_ob times the measured yaw rate" in ours and "+-0.05" in ours
    ex["dob_d_r_mean_convergence_s"] = None
    assert _yaw_observer_claim(ex)[2] is False

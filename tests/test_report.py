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

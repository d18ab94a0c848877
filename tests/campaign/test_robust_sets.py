"""The shipped robust ASMC set on the robustness campaign's samples its PSO-only version failed.

docs/campaigns.md ("Why the ASMC's x and y do not settle") traced two of them: sample 79, where the
leakage let the reaching gain ch_x relax to its floor in a gusty hold and x left the band for good, and
sample 445, where the extra z gain at its 3.63 ceiling braked the climb at zero collective and the pitch
then swung +-52 deg (x overshoot 19.9 %). The set re-set by hand ("The robust ASMC, re-set": leak 0,
k_z_max 1.0, k1 1.5) must fly both within every target, as the tuned SMC does.
"""

import pytest

from px4_smc.campaign.flight import fly_sample
from px4_smc.campaign.spec import load_spec


@pytest.fixture(scope="module")
def spec():
    return load_spec("robustness")


@pytest.mark.parametrize("index", [79, 445])
def test_robust_asmc_flies_the_traced_failures_within_the_targets(spec, index):
    row, = fly_sample(spec, index, "step", labels=("asmc:robust",))
    assert not row["diverged"]
    for ax in ("x", "y"):
        assert row[f"{ax}_settling_time_s"] is not None and row[f"{ax}_settling_time_s"] <= 2.4, (ax, row)
        assert row[f"{ax}_overshoot_pct"] <= 4.5, (ax, row)
    assert row["z_settling_time_s"] <= 3.311 and row["z_overshoot_pct"] <= 3.1
    assert row["targets_met"] is True

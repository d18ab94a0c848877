"""scripts/px4_sitl_campaign.py maps the node's scenario clock onto PX4's log clock (for the ground truth)."""

import numpy as np
import pytest
from campaign_script import load_campaign_script


def _step_flight(t):
    """The step scenario's shape: a 20 m climb at 5 s, 4 m in x and y at 15 s (smooth first-order steps)."""
    def rise(t0, tau):
        return np.where(t > t0, 1.0 - np.exp(-(t - t0) / tau), 0.0)
    return {"z": -20.0 * rise(5.0, 0.8), "x": 4.0 * rise(15.0, 0.5), "y": 4.0 * rise(15.0, 0.6)}


def test_clock_map_recovers_offset_and_rate_of_a_slower_lockstep_clock():
    c = load_campaign_script()
    t_node = np.arange(0.0, 40.0, 0.01)            # the node's scenario clock, 100 Hz
    t_px4 = np.arange(1000.0, 1030.0, 0.008)       # PX4's, 125 Hz, running at 0.7 of the node's
    on_px4 = _step_flight((t_px4 - 1000.0) / 0.7)
    a, b, resid, n = c.map_clocks(t_node, _step_flight(t_node), t_px4, on_px4)
    assert n == 10 and abs(a - 1000.0) < 2e-3 and abs(b - 0.7) < 1e-4 and resid < 2e-3
    # another flight (the x/y step 3 s later on PX4's clock) does not map: one line, not a wrong score
    late = _step_flight((t_px4 - 1000.0) / 0.7 - np.where(t_px4 > 1009.0, 3.0, 0.0))
    with pytest.raises(ValueError, match="do not map"):
        c.map_clocks(t_node, _step_flight(t_node), t_px4, late)
    with pytest.raises(ValueError, match="fewer than 3"):
        c.map_clocks(t_node, {ax: np.zeros_like(t_node) for ax in "xyz"}, t_px4, on_px4)

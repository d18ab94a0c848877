"""simulate --inner / --outer-rate: the node's structure (outer law at the telemetry rate, PX4 inner) in-process."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from px4_smc.offboard.laws import OuterAtRate


class _Counting:
    name = "count"

    def initial_state(self):
        return 0

    def step(self, state, est, sp, dt):
        return ("target", state + 1, dt), state + 1, {"n": float(state + 1)}


def test_outer_law_runs_at_the_first_control_step_after_each_period_and_is_held_between():
    law = OuterAtRate(_Counting(), 100.0)
    st = law.initial_state()
    fired, dts = [], []
    clock = 0.0
    for i in range(26):  # 250 Hz control steps over 0.1 s
        target, st, out = law.step(st, None, None, 0.004)
        if i == 0 or target != prev:
            fired.append(round(clock, 6))
            dts.append(round(target[2], 6))
        prev = target
        clock += 0.004
    assert fired == [0.0, 0.012, 0.02, 0.032, 0.04, 0.052, 0.06, 0.072, 0.08, 0.092, 0.1]
    assert dts[1:] == [0.012, 0.008] * 5  # dt = time since the law's previous step
    with pytest.raises(ValueError):
        OuterAtRate(_Counting(), 0.0)


def test_simulate_cli_inner_px4_outer_rate():
    out = subprocess.run([sys.executable, "-m", "px4_smc.cli", "simulate", "step", "--inner", "px4",
                          "--outer-rate", "100", "--duration", "6", "--json"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["extras"]["inner"] == "px4" and d["extras"]["outer_rate_hz"] == 100.0
    bad = subprocess.run([sys.executable, "-m", "px4_smc.cli", "simulate", "step", "--outer-rate", "-1",
                          "--duration", "1"], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "--outer-rate" in bad.stderr

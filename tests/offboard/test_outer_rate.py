"""simulate --inner / --outer-rate: the node's structure (outer law at the telemetry rate, PX4 inner) in-process."""

from __future__ import annotations

import subprocess
import sys

import pytest

from px4_smc.control.wrappers import OuterAtRate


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


def test_simulate_cli_inner_px4_outer_rate(tmp_path):
    """What the flight did, not what the JSON echoes: at --outer-rate 100 the outer law's commanded
    attitude and thrust change only at 10 ms boundaries of the 250 Hz control clock (4 ms), and at
    --outer-rate 250 at every step."""
    import numpy as np

    def changes(rate):
        out = subprocess.run([sys.executable, "-m", "px4_smc.cli", "simulate", "step", "--inner", "px4",
                              "--outer-rate", str(rate), "--duration", "10", "--out", str(tmp_path / str(rate))],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        d = np.genfromtxt(tmp_path / str(rate) / "step_smc.csv", delimiter=",", names=True)
        cmd = np.column_stack([d["des_phi"], d["des_theta"], d["tau_T"]])
        moved = np.any(np.diff(cmd, axis=0) != 0.0, axis=1)
        return d["t"][1:][moved]

    t100 = changes(100)
    assert t100.size > 100  # the climb moves the thrust command
    gaps = np.diff(t100)
    assert np.min(gaps) >= 0.008 - 1e-9  # never two 4 ms steps in a row: the law is held between its runs
    busy = gaps[gaps < 0.02]  # while the command moves: 12 ms / 8 ms alternating, 10 ms on average
    assert abs(np.mean(busy) - 0.010) < 2e-4, np.mean(busy)
    t250 = changes(250)
    assert np.min(np.diff(t250)) < 0.0041 and t250.size > 2 * t100.size
    bad = subprocess.run([sys.executable, "-m", "px4_smc.cli", "simulate", "step", "--outer-rate", "-1",
                          "--duration", "1"], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "--outer-rate" in bad.stderr

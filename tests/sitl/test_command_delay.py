"""The airframe's command delay (Px4Airframe.command_delay): the allocator's motor commands reach the
rotors a fixed number of control steps later. simulate and the fake vehicle step :class:`CommandDelay`; the
compiled PX4 rollout has its own ring of the same semantics, held to simulate --airframe on jmavsim_iris
(2 steps) within 1e-9 by tests/test_fast_rollout.py; the calibration it is for (jMAVSim's yaw) by
tests/offboard/test_jmavsim_prediction.py."""

from __future__ import annotations

import numpy as np
import pytest

from px4_smc.config import ConfigError
from px4_smc.model.px4_airframe import CommandDelay, airframe_path, load_airframe


def test_the_queue_returns_the_command_of_n_steps_before_and_the_first_until_then():
    d = CommandDelay(2)
    got = [float(d(np.array([k, 0.0, 0.0, 0.0]))[0]) for k in range(6)]
    assert got == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]
    d.reset()  # a restart: the queue starts again from the next command
    assert float(d(np.array([9.0, 0, 0, 0]))[0]) == 9.0 and float(d(np.array([10.0, 0, 0, 0]))[0]) == 9.0
    z = CommandDelay(0)
    c = np.array([1.0, 2.0, 3.0, 4.0])
    assert z(c) is c


def test_held_commands_are_copies_not_the_callers_array():
    d = CommandDelay(1)
    c = np.array([1.0, 1.0, 1.0, 1.0])
    d(c)
    c[:] = 5.0  # the allocator reuses its output array
    assert np.all(d(c) == 1.0)


def test_shipped_airframes_and_steps_at_the_control_rate():
    jm, sih = load_airframe("jmavsim_iris"), load_airframe("sih_quadx")
    assert jm.command_delay == 0.008 and sih.command_delay == 0.0
    assert jm.command_delay_steps(0.004) == 2 and sih.command_delay_steps(0.004) == 0
    assert jm.command_delay_steps(0.003) == 3  # to the nearest step: 2.67


@pytest.mark.parametrize("value", [-0.001, "soon", float("nan")])
def test_bad_command_delay_names_the_file_and_key(tmp_path, value):
    text = airframe_path("jmavsim_iris").read_text().replace("command_delay: 0.008", f"command_delay: {value}")
    p = tmp_path / "af.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="motor.command_delay") as exc:
        load_airframe(p)
    assert str(p) in str(exc.value)

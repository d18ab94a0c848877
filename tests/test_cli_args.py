"""Bad command-line numbers: one line on stderr and exit code 2, before anything runs."""

from __future__ import annotations

import pytest

from px4_smc.cli import main

BAD = [
    ["simulate", "step", "--duration", "-5"],
    ["simulate", "step", "--outer-rate", "0"],
    ["simulate", "step", "--seed", "-1"],
    ["simulate", "step", "--seed", "1.5"],
    ["fly", "--rate", "-3"],
    ["fly", "--tilt-max", "nan"],
    ["fly", "--geofence", "1", "2", "3", "4", "5", "x"],
    ["tune", "--controller", "smc", "--out", "x.yaml", "--lr", "2"],
    ["tune", "--controller", "smc", "--out", "x.yaml", "--particles", "0"],
    ["reproduce", "--workers", "0"],
    ["replay", "x.ulg", "--from", "inf"],
    ["fake-vehicle", "--duration", "-1"],
    ["simulate"],  # missing scenario
    ["no-such-command"],
]


@pytest.mark.parametrize("argv", BAD, ids=lambda a: " ".join(a))
def test_bad_arguments_are_one_line_and_exit_2(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written, wherever the command would have written
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("px4-smc") and "error:" in err, err
    assert list(tmp_path.iterdir()) == []


def test_no_autopilot_on_the_link_says_so_in_one_line(capsys, monkeypatch):
    """A TimeoutError carries no text: the line must still say what was not heard, and for how long."""
    import px4_smc.offboard.flight as flight

    async def silent(req, cfg):
        raise TimeoutError()

    monkeypatch.setattr(flight, "run_flight", silent)
    assert main(["fly", "--connect", "udpin://127.0.0.1:14999", "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no HEARTBEAT or telemetry from the autopilot within 10 s" in err, err


def test_number_accepts_exactly_the_finite_values_in_range():
    import argparse
    import math

    from hypothesis import given
    from hypothesis import strategies as st

    from px4_smc.commands.common import number

    parse = number(gt=0.0, le=10.0)
    parse_int = number(int, ge=0)

    @given(st.one_of(st.text(max_size=12), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                     st.integers(-10**20, 10**20).map(str)))
    def check(text):
        for p, ok in ((parse, lambda v: math.isfinite(v) and 0.0 < v <= 10.0), (parse_int, lambda v: v >= 0)):
            try:
                v = p(text)
            except argparse.ArgumentTypeError as exc:
                assert "expected" in str(exc) and "\n" not in str(exc)
            else:
                assert ok(v), (text, v)

    check()

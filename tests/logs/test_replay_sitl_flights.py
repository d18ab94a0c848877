"""``px4-smc replay`` on real PX4 SITL flights: PX4's own log and the node's log of the same flight.

The logs are in ../shared/px4-sitl-flights (README there): PX4 main of 2025-02-13 flying
the step scenario with the project's SMC offboard (attitude setpoints), SIH and jMAVSim.
What the two logs of one flight share is the attitude setpoint (the node's command, which
PX4 logs as vehicle_attitude_setpoint) and the flown state; PX4 logs no position setpoint
while an offboard attitude controller flies, so the position steps are the node's alone.

Checked here, on the real bytes:

* every step PX4's log shows is one the node's log shows too, at the same time (the clocks
  aligned at arming), with Mp and Ts within 10 %; on the attitude setpoint the two find the
  same steps;
* a hold ends at disarm (the flight that flipped at takeoff: no step after the failsafe);
* no setpoint is held across the stretch where PX4 published none (the AUTO_LAND yaw
  setpoint is not compared with the last one from before OFFBOARD);
* PX4's event texts carry no ANSI colour codes, in the text output or the JSON.
"""

from __future__ import annotations

import json
import lzma
import re
from pathlib import Path

import numpy as np
import pytest

from px4_smc.cli import main
from px4_smc.logs import load_flight
from px4_smc.logs.node_log import NODE_TOPICS
from px4_smc.logs.score import flight_series, score_log

SHARED = Path(__file__).resolve().parents[2].parent / "shared"
FLIGHTS = SHARED / "px4-sitl-flights"
#: Logs the project keeps itself (tests/logs/data/README.md says how each was flown).
DATA = Path(__file__).resolve().parent / "data"

pytestmark = pytest.mark.skipif(not FLIGHTS.is_dir(), reason=f"{FLIGHTS} not available")

PAIRS = ("sih_smc_default", "jmavsim_smc_delaycomp_off")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Decompressed copies (the .ulg.xz files are read-only and compressed), made on first use."""
    out = tmp_path_factory.mktemp("sitl")
    cache: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in cache:
            src = FLIGHTS / f"{name}.ulg.xz"
            if not src.exists() and (DATA / f"{name}.ulg.xz").exists():
                src = DATA / f"{name}.ulg.xz"
            if not src.exists():
                src = FLIGHTS / f"{name}.ulg"
                cache[name] = src
            else:
                dst = out / f"{name}.ulg"
                dst.write_bytes(lzma.decompress(src.read_bytes()))
                cache[name] = dst
        return cache[name]

    return get


_SCORED: dict[str, tuple] = {}


def scored(logs, name):
    if name not in _SCORED:
        flight = load_flight(logs(name), NODE_TOPICS)
        s = flight_series(flight)
        _SCORED[name] = (flight, s, score_log(s))
    return _SCORED[name]


def _arm_time_px4(s) -> float:
    return s.armed[0].t0


def _arm_time_node(flight, s) -> float:
    """The node's ARM acknowledgement, on its scenario clock (its HEARTBEAT-based armed state lags by
    up to the 1 s heartbeat period)."""
    t = [tt for tt, text in s.events if text.startswith("ARM: MAV_RESULT_ACCEPTED")]
    assert t, "the node's log records its ARM command"
    return t[0]


def _base(axis: str) -> str:
    return re.sub(r"\d+$", "", axis)


@pytest.mark.parametrize("flight_name", PAIRS)
def test_px4_and_node_logs_of_one_flight_find_the_same_steps(logs, flight_name):
    pf, ps, px = scored(logs, f"{flight_name}_px4")
    nf, ns, nx = scored(logs, f"{flight_name}_node")
    offset = _arm_time_px4(ps) - _arm_time_node(nf, ns)  # PX4 log time - node scenario time
    px_steps, n_steps = px["extras"]["steps"], nx["extras"]["steps"]
    assert px_steps, "PX4's log shows the yaw step of the attitude setpoint"
    for st in px_steps:
        match = [m for m in n_steps if _base(m["axis"]) == _base(st["axis"])
                 and abs(m["t_s"] + offset - st["t_s"]) < 0.1]
        assert len(match) == 1, (st, n_steps)
        m = match[0]
        size = abs(st["to"] - st["from"])
        assert abs(m["from"] - st["from"]) < 0.02 * size and abs(m["to"] - st["to"]) < 0.02 * size
        a, b = px["axes"][st["axis"]], nx["axes"][m["axis"]]
        for key in ("overshoot_pct", "settling_time_s"):
            assert (a[key] is None) == (b[key] is None), (key, a[key], b[key])
            if a[key] is not None:
                assert a[key] == pytest.approx(b[key], rel=0.10), (st["axis"], key)
    # on the one reference both logs carry, the attitude setpoint, they find the same steps
    att = ("roll", "pitch", "hdg")
    assert sorted(_base(s["axis"]) for s in px_steps if _base(s["axis"]) in att) == \
        sorted(_base(s["axis"]) for s in n_steps if _base(s["axis"]) in att)
    # the node's position steps are its own: PX4 logged no position setpoint while OFFBOARD flew
    off = [iv for iv in ps.modes if iv.label == "OFFBOARD" and iv.duration > 10.0]
    assert off and ps.psp_t is not None
    assert not np.any((ps.psp_t > off[0].t0 + 1.0) & (ps.psp_t < off[0].t1 - 1.0))
    assert {"x", "y", "z", "yaw"} <= {s["axis"] for s in n_steps}
    assert not any(_base(s["axis"]) in ("x", "y", "z", "yaw") for s in px_steps)


def test_no_setpoint_is_held_across_the_offboard_stretch(logs):
    """AUTO_LAND's yaw setpoint (where the vehicle is heading) is no step from the last loiter setpoint
    of before OFFBOARD, and the heading error is scored only where PX4 published a setpoint."""
    _, s, d = scored(logs, "sih_smc_default_px4")
    assert not any(st["source"] == "position setpoint" for st in d["extras"]["steps"])
    land = [iv for iv in s.modes if iv.label == "AUTO_LAND"][0]
    yaw = d["axes"]["yaw~"]
    assert max(abs(yaw["err_min"]), abs(yaw["err_max"])) < 2.0  # deg: the landing holds its heading
    n_land = np.sum((s.pos_t >= land.t0) & (s.pos_t <= s.armed[0].t1))
    n_1s = np.sum((s.pos_t >= land.t0) & (s.pos_t < land.t0 + 1.0))
    # AUTO_LAND, and the last loiter setpoint held its 1 s (max age) into the armed time; nothing of the
    # 61 s of OFFBOARD (it was 7628 samples when the stale setpoint was held)
    assert n_land <= yaw["samples"] <= n_land + n_1s


def test_pieces_end_at_disarm(logs):
    """The flight that flipped: PX4 disarmed by failsafe 1.3 s after takeoff; the node streamed its
    setpoints for 60 s more. Its climb at 5 s (scenario time) comes after the disarm: no step."""
    _, ps, px = scored(logs, "sih_smc_flip_at_takeoff_px4")
    _, ns, nx = scored(logs, "sih_smc_flip_at_takeoff_node")
    assert len(ps.armed) == 1 and ps.armed[0].duration < 3.0
    assert len(ns.armed) == 1 and ns.armed[0].t1 < 5.0  # as the node heard it
    assert px["extras"]["steps"] == [] and nx["extras"]["steps"] == []
    assert "z" not in nx["axes"]


def test_event_texts_have_no_ansi_codes(logs, capsys):
    path = logs("sih_smc_default_px4")
    assert main(["replay", str(path)]) == 0
    text = capsys.readouterr().out
    assert main(["replay", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    events = [e[1] for e in d["extras"]["events"]]
    assert "[commander] Ready for takeoff!" in events  # logged as \x1b[32mReady for takeoff!\x1b[0m
    assert "[commander] Armed by external command" in events  # logged with a trailing tab
    assert not any("\x1b" in e or "[0m" in e for e in events)
    assert "\x1b" not in text and "Ready for takeoff!" in text


#: Stock PX4 (its own position controller) flying the step scenario offboard on SIH, PX4's log
#: (tests/logs/data: ../shared has only the node's SMC flights).
STOCK = "sih_px4_position_px4"


def test_stock_px4_position_steps_are_all_found(logs):
    """z to 20 m up, then x and y to 4 m at once, then yaw 90 deg, then AUTO_LAND: four steps, each
    scored with the step metrics (y's hold runs on into AUTO_LAND, whose setpoint drifts; z's first
    finite setpoint may follow PX4's NaNs)."""
    _, _, d = scored(logs, STOCK)
    steps: dict[str, dict] = {}
    for st in d["extras"]["steps"]:  # the largest step on each axis (PX4 may also step yaw to 0 at takeoff)
        ax = _base(st["axis"])
        if st["source"] == "position setpoint" and abs(st["to"] - st["from"]) > abs(
                steps.get(ax, {"to": 0.0, "from": 0.0})["to"] - steps.get(ax, {"to": 0.0, "from": 0.0})["from"]):
            steps[ax] = st
    for ax, size in (("x", 4.0), ("y", 4.0), ("z", -20.0), ("yaw", 90.0)):
        assert ax in steps, (ax, d["extras"]["steps"])
        assert steps[ax]["to"] - steps[ax]["from"] == pytest.approx(size, rel=0.03), ax
        assert d["axes"][steps[ax]["axis"]]["overshoot_pct"] is not None, ax
    assert steps["x"]["t_s"] == pytest.approx(steps["y"]["t_s"], abs=0.05)
    assert steps["z"]["t_s"] < steps["x"]["t_s"] < steps["yaw"]["t_s"]


def test_stock_flight_px4_and_node_logs_agree_on_every_position_step(logs):
    """Stock PX4 flying the step (its position controller on the node's position setpoints): here PX4 logs
    the position setpoint too, so both logs of the one flight must find the x, y, z and yaw steps at the
    same instants (clocks aligned at arming) and score them alike (Mp and Ts within 10 %)."""
    pf, ps, px = scored(logs, STOCK)
    nf, ns, nx = scored(logs, "sih_px4_position_node")
    offset = _arm_time_px4(ps) - _arm_time_node(nf, ns)
    pos = ("x", "y", "z", "yaw")
    p_steps = [s for s in px["extras"]["steps"] if _base(s["axis"]) in pos and s["source"] == "position setpoint"]
    n_steps = [s for s in nx["extras"]["steps"] if _base(s["axis"]) in pos]
    assert sorted(_base(s["axis"]) for s in n_steps) == sorted(pos)
    for m in n_steps:
        match = [s for s in p_steps if _base(s["axis"]) == _base(m["axis"]) and abs(m["t_s"] + offset - s["t_s"]) < 0.1]
        assert len(match) == 1, (m, p_steps)
        a, b = px["axes"][match[0]["axis"]], nx["axes"][m["axis"]]
        for key in ("overshoot_pct", "settling_time_s"):
            assert (a[key] is None) == (b[key] is None), (m["axis"], key, a[key], b[key])
            if a[key] is not None:
                assert a[key] == pytest.approx(b[key], rel=0.10, abs=0.05), (m["axis"], key)

"""PSO tuning (section 2.4): search space, stability by construction, determinism, resume, executors, CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from px4_smc.cli import main
from px4_smc.control.smc import stability_violations
from px4_smc.gains import load_gains
from px4_smc.tuning.pso import PsoParams, init_swarm, move_swarm, update_bests
from px4_smc.tuning.run import load_checkpoint, tune
from px4_smc.tuning.space import load_space, space_path

SHORT = """controller: smc
scenario: tuning
duration: 2.0
fixed: {epsilon: 0.5, k1: 0.001, k3: 0.1, k_ob: 5.0, b1x: 0.74, b2x: 1.43, b1y: 0.59, b2y: 1.09,
        b4: 0.02, k5: 0.04, k7: 0.31}
bounds:
  a1: [0.5, 10.0]
  a2: [0.5, 20.0]
  c_x: [0.01, 5.0]
  c_y: [0.01, 5.0]
  b3: [0.0, 10.0]
  a3: [1.0, 30.0]
  a4: [0.5, 15.0]
"""


@pytest.fixture()
def short_space(tmp_path):
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return load_space(p)


def test_shipped_space_loads():
    s = load_space(space_path("smc"))
    assert s.controller == "smc" and s.dim == 14 and s.duration == 30.0
    assert not set(s.names) & {"k2", "k4", "k6", "k8"}


def test_every_particle_is_stabilising(cfg):
    """Dependent gains derived from the free ones satisfy every section 2.2 condition."""
    s = load_space(space_path("smc"))
    rng = np.random.default_rng(7)
    for _ in range(200):
        x = s.low + rng.random(s.dim) * (s.high - s.low)
        assert stability_violations(s.gains(x, cfg.vehicle), cfg.vehicle) == []


def test_pso_update_is_eq44_and_stays_in_bounds():
    low, high = np.zeros(3), np.ones(3)
    x, v = init_swarm(5, low, high, seed=1)
    st = update_bests(0, x, v, np.arange(5.0), None)
    assert st.gbest_index == 4 and np.array_equal(st.gbest, x[4])
    p = PsoParams(omega=0.4, c1=0.5, c2=0.5, lr=0.5)
    x2, v2 = move_swarm(st, p, low, high, seed=1)
    rng = np.random.default_rng(np.random.SeedSequence([1, 1]))
    r1, r2 = rng.random(x.shape), rng.random(x.shape)
    v_ref = 0.4 * v + 0.5 * r1 * (st.pbest - x) + 0.5 * r2 * (st.gbest - x)
    assert np.allclose(v2, v_ref) and np.allclose(x2, np.clip(x + 0.5 * v_ref, 0, 1))
    st2 = update_bests(1, x2, v2, np.array([9.0, 0, 0, 0, 0]), st)
    assert st2.gbest_index == 0 and st2.gbest_score == 9.0 and st2.pbest_score[4] == 4.0


def test_tiny_pso_is_deterministic_and_resume_equals_uninterrupted(cfg, short_space, tmp_path):
    kw = dict(particles=3, iterations=3, seed=5, executor="serial")
    a = tune(short_space, cfg, checkpoint_dir=tmp_path / "a", **kw)
    b = tune(short_space, cfg, checkpoint_dir=tmp_path / "b", **kw)
    assert a.state.gbest_score == b.state.gbest_score and np.array_equal(a.state.gbest, b.state.gbest)
    assert a.state.history == b.state.history
    assert [h["iteration"] for h in a.state.history] == [0, 1, 2]
    # "kill" after iteration 0, then resume from the checkpoint
    tune(short_space, cfg, checkpoint_dir=tmp_path / "c", stop_after=0, **kw)
    assert load_checkpoint(tmp_path / "c")[1].iteration == 0
    c = tune(short_space, cfg, checkpoint_dir=tmp_path / "c", resume=True, **kw)
    assert c.state.gbest_score == a.state.gbest_score and np.array_equal(c.state.gbest, a.state.gbest)
    assert c.state.history == a.state.history and np.array_equal(c.state.x, a.state.x)
    assert stability_violations(a.gains, cfg.vehicle) == []
    # best score never decreases
    best = [h["best"] for h in a.state.history]
    assert best == sorted(best)


def test_local_processes_give_the_serial_result(cfg, short_space):
    kw = dict(particles=4, iterations=2, seed=2)
    s = tune(short_space, cfg, executor="serial", **kw)
    p = tune(short_space, cfg, executor="local:2", **kw)
    assert p.state.history == s.state.history and np.array_equal(p.state.gbest, s.state.gbest)


def test_batch_executor_scores_a_seeded_swarm_as_the_per_flight_path(cfg):
    """The batch (one compiled call per flight and chunk of lanes) and the per-flight path score a seeded
    swarm identically: two flights, sensor noise, chunks of 2 lanes (so the pipeline of flying one call
    while scoring the one before runs), and a lane that raises in the kernel (the per-flight path's 0)."""
    from px4_smc.control import smc as smc_mod
    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning.executor import BatchExecutor, FlightJob, evaluate_chunk, make_executor
    from px4_smc.tuning.rollout import NoiseSpec, batch_available, pack_gains, prepare_flight

    if not batch_available():
        pytest.skip("the batch path needs numba")
    s = load_space(space_path("smc"))
    rng = np.random.default_rng(4)
    swarm = [pack_gains("smc", s.gains(s.low + rng.random(s.dim) * (s.high - s.low), cfg.vehicle))
             for _ in range(5)]
    broken = list(swarm[3])
    broken[smc_mod.G_EPS] = 0.0
    swarm[3] = tuple(broken)
    a = prepare_flight(load_scenario("tuning"), cfg, 3.0)
    b = prepare_flight(load_scenario("step"), cfg, 6.0, outer_delay=0.02)
    job = FlightJob("smc", a, 3.0, NoiseSpec(), 9, "normalized", more=((b, 6.0),))
    ref = evaluate_chunk(job, swarm)
    ex = BatchExecutor(job, threads=2, lanes=2)
    try:
        got = ex.map(swarm)
    finally:
        ex.close()
    assert got == ref
    assert got[3]["total"] == 0.0 and len({r["total"] for r in got}) == len(got)
    default = make_executor("local", job)
    default.close()
    assert default.name.startswith("batch")
    for bad in ("batch:0", "batch:x", "processes:0"):
        with pytest.raises(ValueError, match="executor"):
            make_executor(bad, job)


def test_batch_tune_is_the_serial_tune_and_resumes_a_serial_checkpoint(cfg, short_space, tmp_path):
    from px4_smc.tuning.rollout import batch_available

    if not batch_available():
        pytest.skip("the batch path needs numba")
    kw = dict(particles=4, iterations=3, seed=2)
    s = tune(short_space, cfg, executor="serial", **kw)
    b = tune(short_space, cfg, executor="batch", **kw)
    assert b.executor.startswith("batch") and b.state.history == s.state.history
    assert np.array_equal(b.state.gbest, s.state.gbest)
    tune(short_space, cfg, executor="serial", checkpoint_dir=tmp_path, stop_after=0, **kw)
    r = tune(short_space, cfg, executor="batch", checkpoint_dir=tmp_path, resume=True, **kw)
    assert r.state.history == s.state.history and np.array_equal(r.state.x, s.state.x)


def test_dask_local_cluster_gives_the_local_result(cfg, short_space):
    distributed = pytest.importorskip("distributed")
    kw = dict(particles=4, iterations=2, seed=2)
    ref = tune(short_space, cfg, executor="serial", **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        addr = cluster.scheduler_address.replace("tcp://", "dask://")
        d = tune(short_space, cfg, executor=addr, **kw)
    assert d.state.history == ref.state.history and np.array_equal(d.state.gbest, ref.state.gbest)


def test_dask_map_feeds_every_worker_and_keeps_the_order(cfg, short_space):
    """On a real cluster: every worker thread gets pieces of the swarm, asked of it by address, and the
    scores come back in the swarm's order, as the serial executor gives them."""
    distributed = pytest.importorskip("distributed")
    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning.executor import DaskExecutor, FlightJob, SerialExecutor
    from px4_smc.tuning.rollout import pack_gains, prepare_flight

    s = short_space
    job = FlightJob("smc", prepare_flight(load_scenario(s.scenario), cfg, 2.0), 2.0)
    gains = [pack_gains("smc", s.gains(s.low + (s.high - s.low) * f, cfg.vehicle))
             for f in np.linspace(0.05, 0.95, 8)]
    ref = SerialExecutor(job).map(gains)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        ex = DaskExecutor(job, cluster.scheduler_address, client=client)
        slots = ex.slots()
        assert len(slots) == 2 and len(set(slots)) == 2
        for _ in range(3):
            with distributed.get_task_stream(client) as ts:
                out = ex.map(gains)
            ran_on = [t["worker"] for t in ts.data if "evaluate_chunk" in str(t["key"])]
            assert len(ran_on) == 8 and set(ran_on) == set(slots), (ran_on, slots)  # 8 pieces of one
            assert out == ref


def test_dask_map_asks_the_next_piece_of_the_thread_that_freed_up(monkeypatch):
    """The map's contract with the scheduler, on a recording client: about PIECES_PER_SLOT pieces a
    thread slot (slots sorted by address, nthreads each), DEPTH of them asked of each slot's worker
    (loosely: allow_other_workers) before any finishes, then the next piece of whichever slot's piece
    finished; the scores in the swarm's order whatever order the pieces finish in."""
    from px4_smc.tuning import executor as ex_mod

    class Future:
        def __init__(self, value):
            self.value = value

        def result(self):
            return self.value

    class RecordingClient:
        def __init__(self):
            self.calls = []

        def nthreads(self):
            return {"tcp://b:2": 2, "tcp://a:1": 1}

        def scheduler_info(self):
            return {"workers": {"tcp://b:2": {"nthreads": 2}, "tcp://a:1": {"nthreads": 1}}}

        def scatter(self, obj, broadcast=False):
            return obj

        def submit(self, fn, job, chunk, **kw):
            self.calls.append((list(chunk), kw["workers"]))
            assert kw["allow_other_workers"] and kw["pure"] is False
            return Future([("scored", g) for g in chunk])

    class LastFirst:
        """Finishes the newest piece first: the worst order for a map that assumed submission order."""

        def __init__(self, client):
            assert isinstance(client, RecordingClient)
            self.pending = []

        def add(self, fut):
            self.pending.append(fut)

        def __iter__(self):
            while self.pending:
                yield self.pending.pop()

    monkeypatch.setattr(ex_mod, "_as_completed", LastFirst)
    client = RecordingClient()
    ex = ex_mod.DaskExecutor(job=None, address="tcp://x:0", client=client)
    monkeypatch.setattr(ex, "PIECES_PER_SLOT", 3)
    assert ex.slots() == ["tcp://a:1", "tcp://b:2", "tcp://b:2"]
    out = ex.map([(i,) for i in range(14)])  # 3 slots x 3 pieces: pieces of ceil(14 / 9) = 2
    assert out == [("scored", (i,)) for i in range(14)]
    a, b = ["tcp://a:1"], ["tcp://b:2"]
    assert ex.map([]) == []
    assert client.calls == [
        ([(0,), (1,)], a), ([(2,), (3,)], b), ([(4,), (5,)], b),  # DEPTH 2: two rounds over the slots
        ([(6,), (7,)], a), ([(8,), (9,)], b), ([(10,), (11,)], b),
        ([(12,), (13,)], b),  # piece 10 finished first: its slot (b's second thread) is asked, not a
    ]


def test_cli_help():
    r = subprocess.run([sys.executable, "-m", "px4_smc.cli", "tune", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--controller" in r.stdout and "--resume" in r.stdout


@pytest.mark.parametrize("body,key", [
    ("controller: smc\nbounds: {k2: [0, 1]}\n", "bounds.k2"),
    ("controller: smc\nbounds: {a1: [2, 1]}\n", "bounds.a1"),
    ("controller: smc\nbounds: {c_x: [0.0, 1]}\n", "bounds.c_x"),
    ("controller: smc\nbounds: {nope: [0, 1]}\n", "bounds.nope"),
    ("controller: smc\nbounds: [1, 2]\n", "bounds"),
    ("controller: quad\nbounds: {a1: [1, 2]}\n", "controller"),
    ("controller: smc\nbounds: {a1: [1, 2]}\n", "missing: a2"),
])
def test_bad_search_space_is_exit_2_one_line(tmp_path, capsys, body, key):
    p = tmp_path / "bad.yaml"
    p.write_text(body)
    rc = main(["tune", "--controller", "smc", "--space", str(p), "--out", str(tmp_path / "g.yaml"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and key in err and str(p) in err


def test_cli_writes_a_loadable_gain_file_plot_and_checkpoint(tmp_path, capsys):
    sp = tmp_path / "short.yaml"
    sp.write_text(SHORT)
    out = tmp_path / "g.yaml"
    rc = main(["tune", "--controller", "smc", "--space", str(sp), "--iterations", "2", "--particles", "2",
               "--executor", "serial", "--seed", "3", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0 and "best" in cap.err
    lg = load_gains(out, "smc")
    assert lg.controller == "smc" and "PSO" in lg.source
    assert (tmp_path / "g.png").stat().st_size > 1000
    ck = json.loads((tmp_path / "g.tune" / "checkpoint.json").read_text())
    assert ck["state"]["iteration"] == 1
    # resuming a finished run with more iterations continues it
    rc = main(["tune", "--controller", "smc", "--space", str(sp), "--iterations", "3", "--particles", "2",
               "--executor", "serial", "--seed", "3", "--out", str(out), "--resume", str(tmp_path / "g.tune"),
               "--quiet"])
    assert rc == 0 and json.loads((tmp_path / "g.tune" / "checkpoint.json").read_text())["state"]["iteration"] == 2
    # the history beside the gain file is the checkpoint's, iteration by iteration (Fig. 12's data)
    hist = json.loads((tmp_path / "g.history.json").read_text())
    ck = json.loads((tmp_path / "g.tune" / "checkpoint.json").read_text())["state"]["history"]
    assert hist["iteration"] == [0, 1, 2] and hist["best"] == [h["best"] for h in ck]
    assert hist["mean"] == [h["mean"] for h in ck]
    assert hist["part_totals"]["z"] == [h["best_breakdown"]["part_totals"]["z"] for h in ck]
    # resuming with other settings is refused in one line
    rc = main(["tune", "--controller", "smc", "--space", str(sp), "--iterations", "3", "--particles", "5",
               "--executor", "serial", "--out", str(out), "--resume", str(tmp_path / "g.tune"), "--quiet"])
    assert rc == 2 and capsys.readouterr().err.count("\n") == 1


# --------------------------------------------------------------------------- several flights, PIDs, start


def test_shipped_spaces_fly_the_tuning_and_the_step_flight():
    """Every controller is tuned on the same objective: the 2.4.2 flight plus the 3.1.1 step scenario."""
    for c, dim in (("smc", 14), ("pid-position", 18), ("pid-rate", 27)):
        s = load_space(space_path(c))
        assert s.controller == c and s.dim == dim and s.weighting == "normalized"
        assert s.flights == (("tuning", 30.0), ("step", None))
        if c != "smc":  # section 2.4.1: PID start from PX4's defaults, inside the bounds
            assert s.start is not None and np.all(s.start >= s.low) and np.all(s.start <= s.high)


def test_start_is_particle_zero_and_leaves_the_other_draws_alone():
    low, high = np.zeros(3), np.ones(3)
    x, v = init_swarm(4, low, high, seed=1)
    xs, vs = init_swarm(4, low, high, seed=1, start=np.array([0.1, 0.2, 2.0]))
    assert np.array_equal(xs[0], [0.1, 0.2, 1.0]) and np.array_equal(xs[1:], x[1:]) and np.array_equal(vs, v)


def test_link_space_adds_a_delayed_step_and_tune_flies_it(tmp_path, capsys):
    """configs/tuning/smc_link.yaml: a third flight with the outer law 40 ms late (10 control steps)."""
    from px4_smc.cli import main

    s = load_space(space_path("smc").parent / "smc_link.yaml")
    assert s.flights == (("tuning", 30.0), ("step", None), ("step", None)) and s.delays == (0.0, 0.0, 0.04)
    assert load_space(space_path("smc")).delays == (0.0, 0.0)
    p = tmp_path / "link.yaml"
    p.write_text(SHORT.replace("scenario: tuning\nduration: 2.0\n", "")
                 + "flights: [{scenario: tuning, duration: 2.0}, {scenario: tuning, duration: 2.0, delay: 0.04}]\n")
    out = tmp_path / "g.yaml"
    assert main(["tune", "--controller", "smc", "--space", str(p), "--iterations", "2", "--particles", "3",
                 "--executor", "serial", "--quiet", "--out", str(out)]) == 0
    assert "outer loop 0.04 s late" in out.read_text()


@pytest.mark.parametrize("extra,key", [
    ("flights: []\n", "flights"),
    ("flights: [{scenario: tuning, delay: -0.1}]\n", "flights[0].delay"),
    ("flights: [{scenario: tuning, delay: .nan}]\n", "flights[0].delay"),
    ("flights: [{scenario: tuning, duration: -1}]\n", "flights[0].duration"),
    ("flights: [{scenario: tuning}]\nscenario: step\n", "flights"),
    ("start: {a1: 1.0}\n", "start"),
])
def test_bad_flights_or_start_is_a_config_error(tmp_path, extra, key):
    from px4_smc.config import ConfigError

    p = tmp_path / "bad.yaml"
    p.write_text(SHORT.replace("scenario: tuning\nduration: 2.0\n", "") + extra)
    with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_space(p)


def test_two_flight_score_is_the_sum_of_each_flights_score(cfg, tmp_path):
    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning.executor import FlightJob, evaluate_chunk
    from px4_smc.tuning.rollout import pack_gains, prepare_flight

    g = pack_gains("smc", load_gains(space_path("smc").parent.parent / "gains" / "smc_paper.yaml").gains)
    a = prepare_flight(load_scenario("tuning"), cfg, 3.0)
    b = prepare_flight(load_scenario("step"), cfg, 8.0)
    one = [evaluate_chunk(FlightJob("smc", p, d, weighting="normalized"), [g])[0] for p, d in ((a, 3.0), (b, 8.0))]
    both = evaluate_chunk(FlightJob("smc", a, 3.0, weighting="normalized", more=((b, 8.0),)), [g])[0]
    assert both["total"] == pytest.approx(one[0]["total"] + one[1]["total"], abs=1e-9)
    assert both["part_totals"]["z"] == pytest.approx(one[0]["part_totals"]["z"] + one[1]["part_totals"]["z"])
    assert set(both["flights"]) == {"tuning", "step"}


PID_SHORT = """controller: pid-rate
flights: [{scenario: tuning, duration: 2.0}, {scenario: step, duration: 6.0}]
score: normalized
fixed: {tilt_max_deg: 50.0, vel_max_xy: 20.0, vel_max_z: 10.0, vel_d_cutoff_hz: 5.0,
        kp_x: 0.95, ki_x: 0.0, kd_x: 0.0, kp_y: 0.95, ki_y: 0.0, kd_y: 0.0, ki_z: 0.0, kd_z: 0.0,
        kp_vx: 1.8, ki_vx: 0.4, kd_vx: 0.2, kp_vy: 1.8, ki_vy: 0.4, kd_vy: 0.2, ki_vz: 2.0, kd_vz: 0.0,
        kp_yaw: 0.56, ki_yaw: 0.28, kd_yaw: 0.2, ki_pitch: 1.3, kd_pitch: 0.15, ki_roll: 1.3, kd_roll: 0.15}
start: {kp_z: 1.0, kp_vz: 4.0, kp_pitch: 0.975, kp_roll: 0.975}
bounds: {kp_z: [0.2, 10.0], kp_vz: [0.5, 20.0], kp_pitch: [0.02, 1.5], kp_roll: [0.02, 1.5]}
"""


def test_tiny_pid_pso_runs_and_writes_a_loadable_gain_file(tmp_path, capsys):
    """PIDs are tuned like the SMC (no stability conditions; a failing particle scores 0, never a crash)."""
    sp = tmp_path / "pid.yaml"
    sp.write_text(PID_SHORT)
    out = tmp_path / "pid_rate.yaml"
    rc = main(["tune", "--controller", "pid-rate", "--space", str(sp), "--iterations", "1", "--particles", "3",
               "--executor", "serial", "--out", str(out), "--quiet"])
    assert rc == 0
    lg = load_gains(out, "pid-rate")
    assert lg.controller == "pid-rate" and "tuning (2.0 s) + step (6.0 s)" in lg.source
    ck = json.loads((tmp_path / "pid_rate.tune" / "checkpoint.json").read_text())
    assert ck["meta"]["space"]["start"] == [1.0, 4.0, 0.975, 0.975]
    assert ck["state"]["x"][0] == [1.0, 4.0, 0.975, 0.975]  # particle 0 of iteration 0 at the start


@pytest.mark.parametrize("airframe", ["sih_quadx", "jmavsim_iris"])
def test_px4_airframe_spaces_load_and_tune_through_pxs_inner_loop(tmp_path, capsys, airframe):
    """configs/tuning/smc_px4_<airframe>.yaml: the outer SMC's gains only, on the airframe with PX4's inner
    loop at 100 Hz, particle 0 the default tuned set's outer gains."""
    s = load_space(space_path("smc").parent / f"smc_px4_{airframe}.yaml")
    assert s.airframe == airframe and s.outer_rate == 100.0 and s.flights == (("tuning", 30.0), ("step", None))
    assert set(s.names) == {"a1", "a2", "b1x", "b2x", "b1y", "b2y", "c_x", "c_y", "b3", "b4"}
    assert s.start is not None
    p = tmp_path / "px4.yaml"
    p.write_text(open(s.path).read().replace("duration: 30.0", "duration: 3.0")
                 .replace("  - scenario: step", "  - scenario: tuning\n    duration: 2.0"))
    out = tmp_path / "g.yaml"
    assert main(["tune", "--controller", "smc", "--space", str(p), "--iterations", "2", "--particles", "3",
                 "--executor", "serial", "--quiet", "--out", str(out), "--checkpoint", str(tmp_path / "ck")]) == 0
    text = out.read_text()
    assert f"PX4 airframe {airframe}" in text and load_gains(out, "smc").gains.a3 == pytest.approx(9.502946823187566)
    meta, state = load_checkpoint(tmp_path / "ck")
    assert meta["space"]["airframe"] == airframe and state.gbest_score > 0


@pytest.mark.parametrize("extra,key", [
    ("airframe: no_such_airframe\n", "no_such_airframe"),
    ("airframe: 3\n", "airframe"),
    ("airframe: sih_quadx\nouter_rate: 0\n", "outer_rate"),
])
def test_bad_airframe_in_a_space_is_a_config_error(tmp_path, extra, key):
    from px4_smc.config import ConfigError

    p = tmp_path / "bad.yaml"
    p.write_text(SHORT + extra)
    with pytest.raises(ConfigError, match=key):
        load_space(p)


def test_convergence_figure_gives_each_part_one_colour_in_every_panel():
    """Figure 12: xy, z and yaw are each drawn in one colour across the four panels (xy was orange in
    "score", where the total took the first colour, and blue in the others)."""
    import matplotlib.pyplot as plt

    from px4_smc.commands.tune import CONVERGENCE_COLORS, convergence_figure
    from matplotlib.colors import to_hex

    parts = ("xy", "z", "yaw")
    history = [{"iteration": k, "best": 10.0 + k, "best_breakdown": {
        "part_totals": {p: 1.0 + k + i for i, p in enumerate(parts)},
        "scores": {p: {"ts": 1.0 * k, "osus": 2.0 * k, "itae": 3.0 * k} for p in parts}}} for k in range(3)]
    fig = convergence_figure(history)
    try:
        seen: dict[str, set] = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                seen.setdefault(line.get_label(), set()).add(to_hex(line.get_color()))
        for p in parts:
            assert seen[p] == {to_hex(CONVERGENCE_COLORS[p])}, p
        assert len({to_hex(CONVERGENCE_COLORS[k]) for k in ("total", *parts)}) == 4
        assert sum(len(ax.get_lines()) for ax in fig.axes) == 4 + 3 * 3
    finally:
        plt.close(fig)


def test_pso_and_json_scores_share_one_step_rule(cfg):
    """The PSO score (eq. 45) and the --json metrics read the same step axes at the same times: the
    step scenario steps z at 5 s, x and y at 15 s, yaw at 40 s; the PSO criteria are the JSON's
    settling times and ITAE (x+y summed); a ramp axis does not step, so PSO gives it no criteria."""
    import math

    from px4_smc.gains import gain_path
    from px4_smc.scenarios import load_scenario
    from px4_smc.scoring import score_flight, step_axes
    from px4_smc.tuning import rollout as R
    from px4_smc.tuning.score import pso_flight_score

    sc = load_scenario("step")
    assert step_axes(sc) == {"x": 15.0, "y": 15.0, "z": 5.0, "yaw": 40.0}
    assert step_axes(load_scenario("flower")) == {"z": 0.0}  # x, y follow the flower, not a step
    assert step_axes(load_scenario("ramp_x")) == {"z": 1.0}
    g = load_gains(gain_path("smc", "tuned"), "smc").gains
    r = R.fly(R.prepare_flight(sc, cfg, 60.0), "smc", g)
    js = score_flight(sc, r.t, r.state[:, :3], r.state[:, 8], r.setpoint)["axes"]
    b = pso_flight_score(r.t, r.state, r.setpoint, sc, r.diverged, 60.0)
    assert math.isfinite(b.criteria["z"]["ts"]) and b.criteria["z"]["ts"] == js["z"]["settling_time_s"]
    assert b.criteria["yaw"]["itae"] == js["yaw"]["itae"]
    assert b.criteria["xy"]["ts"] == js["x"]["settling_time_s"] + js["y"]["settling_time_s"]
    ramp = load_scenario("ramp_x")
    r = R.fly(R.prepare_flight(ramp, cfg, 12.0), "smc", g)
    b = pso_flight_score(r.t, r.state, r.setpoint, ramp, r.diverged, 12.0)
    assert all(math.isnan(v) for v in b.criteria["xy"].values()) and b.part_totals["xy"] == 0.0


def test_targets_score_counts_targets_met_and_their_distance_by_hand():
    """200 per target met less the distance (ratio / 3), 0 for a never-reached metric; the overshoot of an
    axis that never rose to 90 % is not met (not moving must not meet it)."""
    from px4_smc.scoring import target_ratios
    from px4_smc.tuning.score import targets_score

    targets = (("x", (("overshoot_pct", 4.5), ("settling_time_s", 3.0))), ("z", (("settling_time_s", 4.0),)),
               ("yaw", (("settling_time_s", 2.5),)))
    axes = {"x": {"overshoot_pct": 2.25, "settling_time_s": 1.5, "rise_time_s": 0.8},
            "y": {"overshoot_pct": 9.0, "settling_time_s": 6.0, "rise_time_s": 0.8},  # no target on y
            "z": {"overshoot_pct": 0.0, "settling_time_s": None, "rise_time_s": 2.0}}  # yaw: no step metrics
    assert target_ratios(axes, targets) == [("x", "overshoot_pct", 0.5), ("x", "settling_time_s", 0.5),
                                            ("z", "settling_time_s", float("inf"))]
    b = targets_score(axes, targets)
    met_half = 100.0 * (1.0 - 0.5 / 3.0) + 100.0
    assert b.scores["xy"]["osus"] == pytest.approx(met_half) and b.scores["xy"]["ts"] == pytest.approx(met_half)
    assert b.scores["z"]["ts"] == 0.0 and b.part_totals["yaw"] == 0.0
    assert b.total == pytest.approx(2 * met_half) and b.criteria["xy"]["ts"] == 0.5
    # just over the limit: the step is lost, the slope stays
    b2 = targets_score({"x": {"overshoot_pct": 4.6, "settling_time_s": 3.3, "rise_time_s": 0.8}}, targets[:1])
    assert b2.total == pytest.approx(100.0 * (1 - 4.6 / 4.5 / 3) + 100.0 * (1 - 1.1 / 3))
    never_rose = {"x": {"overshoot_pct": 0.0, "settling_time_s": 2.0, "rise_time_s": None}}
    assert target_ratios(never_rose, targets[:1])[0] == ("x", "overshoot_pct", float("inf"))


def test_targets_space_tunes_on_the_targets_score(cfg, tmp_path, capsys):
    """``score: targets``: the particle's score is targets_score of its flight, recomputed here from a
    flight of the written gains; without targets the space is a one-line error naming the key."""
    from px4_smc.config import ConfigError
    from px4_smc.scenarios import load_scenario
    from px4_smc.scoring import step_metrics
    from px4_smc.tuning.rollout import fly, pack_gains, prepare_flight
    from px4_smc.tuning.score import targets_score

    body = SHORT.replace("scenario: tuning\nduration: 2.0\n", "scenario: step\nduration: 20.0\n") + (
        "score: targets\nsettling_band: 0.05\n"
        "targets: {x: {overshoot_pct: 4.5, settling_time_s: 3.0}, z: {overshoot_pct: 3.0, settling_time_s: 4.0}}\n")
    sp = tmp_path / "targets.yaml"
    sp.write_text(body)
    s = load_space(sp)
    assert s.weighting == "targets" and s.settling_band == 0.05 and s.targets[1] == (
        "z", (("overshoot_pct", 3.0), ("settling_time_s", 4.0)))
    out = tmp_path / "g.yaml"
    assert main(["tune", "--controller", "smc", "--space", str(sp), "--iterations", "2", "--particles", "3",
                 "--executor", "serial", "--quiet", "--out", str(out), "--checkpoint", str(tmp_path / "ck")]) == 0
    text = out.read_text()
    assert "targets score (x Mp <= 4.5 %, Ts <= 3 s; z Mp <= 3 %, Ts <= 4 s, 5 % band)" in " ".join(text.split())
    _, state = load_checkpoint(tmp_path / "ck")
    sc = load_scenario("step")
    r = fly(prepare_flight(sc, cfg, 20.0), "smc", pack_gains("smc", load_gains(out, "smc").gains))
    again = targets_score(step_metrics(sc, r.t, r.state[:, 0:3], r.state[:, 8], r.setpoint, 0.05), s.targets)
    assert state.gbest_score == pytest.approx(again.total, abs=1e-9) and 0 < again.total <= 4 * 200
    sp.write_text(body.replace("score: targets\n", "score: normalized\n"))
    with pytest.raises(ConfigError, match="score"):
        load_space(sp)
    sp.write_text(body.split("targets: {")[0])
    rc = main(["tune", "--controller", "smc", "--space", str(sp), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "targets" in err and str(sp) in err

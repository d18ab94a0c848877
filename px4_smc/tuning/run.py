"""One PSO tuning run (section 2.4): swarm + fast rollout + executor + checkpoints.

The checkpoint (``<dir>/checkpoint.json``) is written atomically (temp file +
``os.replace``) after every iteration; :func:`tune` with ``resume=True``
continues from it and ends with the same result as an uninterrupted run with
the same seed (the random numbers of iteration k depend only on (seed, k)).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..config import ConfigError
from ..io_util import progress_line
from ..params import Config
from ..scenarios import load_scenario
from .executor import FlightJob, make_executor
from .pso import PsoParams, SwarmState, init_swarm, move_swarm, update_bests
from .rollout import NoiseSpec, pack_gains, prepare_flight
from .space import SearchSpace

__all__ = ["TuneResult", "tune", "load_checkpoint", "write_json_atomic", "CHECKPOINT_NAME"]

CHECKPOINT_NAME = "checkpoint.json"


@dataclass
class TuneResult:
    """The outcome of a run."""

    state: SwarmState
    gains: Any  # the controller's gains dataclass of Gbest
    values: dict[str, float]  # every gain of Gbest
    breakdown: dict[str, Any]  # score of Gbest (breakdown_to_dict)
    flights: int
    wall_s: float
    executor: str


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` via a temp file in the same folder and ``os.replace``."""
    path = Path(path)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with open(tmp, "w") as f:
        json.dump(data, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _space_id(space: SearchSpace) -> dict[str, Any]:
    return {"controller": space.controller, "names": list(space.names), "low": space.low.tolist(),
            "high": space.high.tolist(), "fixed": space.fixed, "scenario": space.scenario,
            "duration": space.duration, "weighting": space.weighting,
            **({"flights": [list(f) for f in space.flights]} if len(space.flights) > 1 else {}),
            **({"start": space.start.tolist()} if space.start is not None else {}),
            **({"delays": list(space.delays)} if any(space.delays) else {}),
            **({"airframe": space.airframe, "outer_rate": space.outer_rate} if space.airframe else {}),
            **({"targets": [[ax, [list(kv) for kv in m]] for ax, m in space.targets]} if space.targets else {}),
            **({"settling_band": space.settling_band} if space.settling_band != 0.02 else {})}


def _meta(space: SearchSpace, cfg: Config, particles: int, seed: int, params: PsoParams,
          noise: NoiseSpec | None, duration: float, px4: Any = None) -> dict[str, Any]:
    vehicle = json.dumps(asdict(cfg.vehicle), sort_keys=True)
    if cfg.plant_overrides:  # a plant apart from the laws' model (unchanged hash without one)
        vehicle += json.dumps([list(kv) for kv in cfg.plant_overrides])
    if px4 is not None:  # the airframe's PX4 loop, plant and the node's profile instead of cfg.vehicle
        vehicle = json.dumps({"pk": list(px4.pk), "alloc": px4.alloc.tolist(), "fac": px4.thr_mdl_fac,
                              "alpha": px4.motor_alpha, "drag": [px4.linear_drag, px4.linear_rot_drag],
                              "vp_outer": list(px4.vp_outer), "scale": px4.thrust_scale,
                              **({"cmd_delay": px4.command_delay_steps} if px4.command_delay_steps else {})},
                             sort_keys=True)
    sim = (cfg.simulation.physics_rate, cfg.simulation.control_rate, cfg.home.gravity)
    return {"space": _space_id(space), "particles": particles, "seed": seed, "pso": asdict(params),
            "noise": None if noise is None else asdict(noise), "duration": duration,
            "model": hashlib.sha256((vehicle + repr(sim)).encode()).hexdigest()[:16]}


def load_checkpoint(directory: str | os.PathLike[str]) -> tuple[dict[str, Any], SwarmState]:
    """(meta, swarm state) of ``<directory>/checkpoint.json``; ConfigError when missing or corrupt."""
    p = Path(directory) / CHECKPOINT_NAME
    try:
        d = json.loads(p.read_text())
        return d["meta"], SwarmState.from_json(d["state"])
    except FileNotFoundError:
        raise ConfigError(str(p), "", "a checkpoint written by px4-smc tune", "no such file") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(str(p), "", "a checkpoint written by px4-smc tune", f"unreadable ({exc})") from None


def tune(
    space: SearchSpace,
    cfg: Config,
    *,
    particles: int = 30,
    iterations: int = 100,
    seed: int = 0,
    params: PsoParams = PsoParams(),
    executor: str = "local",
    checkpoint_dir: str | os.PathLike[str] | None = None,
    resume: bool = False,
    noise: NoiseSpec | None = None,
    progress: Callable[[int, int, float, float], None] | None = None,
    stop_after: int | None = None,
    more_flights: tuple = (),
    more_meta: Any = None,
) -> TuneResult:
    """Run (or resume) a PSO over ``space``; ``iterations`` rounds of ``particles`` flights.

    Parameters
    ----------
    space : SearchSpace
    cfg : Config
        Vehicle, gravity and the simulation rates.
    particles, iterations, seed, params
        Swarm size N, rounds K (iteration 0 is the initial swarm), seed, eq. (44) constants.
    executor : str
        ``local`` (``batch`` with numba, else ``processes``), ``batch[:N]``, ``processes``, ``local:N``,
        ``serial`` or ``dask://HOST:PORT`` (:func:`~px4_smc.tuning.executor.make_executor`); every one
        gives the same scores.
    checkpoint_dir : path, optional
        Where ``checkpoint.json`` goes after every iteration (none if None).
    resume : bool
        Continue from ``checkpoint_dir``; its run settings must match these.
    noise : NoiseSpec, optional
        Sensor white noise on the state the controller sees (None: the noise-free model).
    progress : callable, optional
        ``progress(iteration, iterations, best, elapsed_s)`` after every iteration.
    stop_after : int, optional
        Stop after this iteration index (tests: simulate a killed run).
    more_flights : tuple of (PreparedFlight, duration)
        Flights every particle flies besides the space's (e.g. sampled plants of a campaign, which
        :func:`px4_smc.campaign.flight.tuning_flights` prepares); their scores add to the particle's.
    more_meta : JSON-able, optional
        What ``more_flights`` are, for the checkpoint: a resume must name the same.
    """
    if particles < 1 or iterations < 1:
        raise ValueError("particles and iterations: expected >= 1")
    preps = []
    for (name, dur), delay in zip(space.flights, space.delays):
        scenario = load_scenario(name)
        dur = dur if dur is not None else scenario.duration
        preps.append((prepare_flight(scenario, cfg, dur, outer_delay=delay, airframe=space.airframe,
                                     outer_rate=space.outer_rate), dur))
    (prep, duration), more = preps[0], tuple(preps[1:]) + tuple(more_flights)
    job = FlightJob(space.controller, prep, duration, noise, seed, space.weighting, more, space.targets,
                    space.settling_band)
    meta = _meta(space, cfg, particles, seed, params, noise, duration, prep.px4)
    if more_flights:
        meta["more_flights"] = more_meta if more_meta is not None else len(more_flights)
    if prep.px4 is not None:  # the plant in the meta's model hash is the airframe's
        meta["model"] = hashlib.sha256((meta["model"] + json.dumps(asdict(prep.px4.profile.vehicle), sort_keys=True)
                                        + repr(prep.vp)).encode()).hexdigest()[:16]
    ckpt = Path(checkpoint_dir) if checkpoint_dir is not None else None

    state: SwarmState | None = None
    if resume:
        if ckpt is None:
            raise ValueError("resume: needs a checkpoint directory")
        old_meta, state = load_checkpoint(ckpt)
        for key in meta:
            if json.dumps(old_meta.get(key), sort_keys=True) != json.dumps(meta[key], sort_keys=True):
                raise ConfigError(str(ckpt / CHECKPOINT_NAME), key,
                                  f"the same {key} as this run (resume with the original settings)",
                                  old_meta.get(key))
    if ckpt is not None:
        ckpt.mkdir(parents=True, exist_ok=True)

    # the dependent gains of section 2.2 for the vehicle the outer law is built for: with an airframe the
    # node's profile of it (as build_position_law re-derives them when the file is flown)
    vehicle = cfg.vehicle if prep.px4 is None else prep.px4.profile.vehicle

    def packed(x: np.ndarray) -> list[tuple]:
        return [pack_gains(space.controller, space.gains(row, vehicle)) for row in x]

    t0 = time.perf_counter()
    flights = 0
    centre = packed((0.5 * (space.low + space.high))[None, :])[0]
    ex = make_executor(executor, job, warm=centre)
    try:
        k = 0 if state is None else state.iteration + 1
        while k < iterations:
            if state is None:
                x, v = init_swarm(particles, space.low, space.high, seed, space.start)
            else:
                x, v = move_swarm(state, params, space.low, space.high, seed)
            results = ex.map(packed(x))
            flights += len(results) * len(job.flights)
            scores = np.array([r["total"] for r in results])
            prev_gi = None if state is None else state.gbest_index
            prev_best = -math.inf if state is None else state.gbest_score
            state = update_bests(k, x, v, scores, state)
            if state.gbest_score > prev_best or prev_gi is None:
                best_bd = results[state.gbest_index]
            else:
                best_bd = state.history[-1]["best_breakdown"]
            state.history.append({"iteration": k, "best": state.gbest_score,
                                  "mean": float(np.mean(scores)), "best_breakdown": best_bd})
            if ckpt is not None:
                write_json_atomic(ckpt / CHECKPOINT_NAME, {"meta": meta, "state": state.to_json()})
            if progress is not None:
                progress(k, iterations, state.gbest_score, time.perf_counter() - t0)
            if stop_after is not None and k >= stop_after:
                break
            k += 1
    finally:
        ex.close()
    assert state is not None
    values = space.values(state.gbest, vehicle)
    return TuneResult(state=state, gains=space.gains(state.gbest, vehicle), values=values,
                      breakdown=state.history[-1]["best_breakdown"], flights=flights,
                      wall_s=time.perf_counter() - t0, executor=ex.name)


def progress_bar(stream=sys.stderr, width: int = 30) -> Callable[[int, int, float, float], None]:
    """A one-line progress bar with the best score, redrawn in place."""

    def draw(k: int, n: int, best: float, elapsed: float) -> None:
        done = k + 1
        progress_line(stream, done, n, f"best {best:8.3f}", elapsed, elapsed / done * (n - done) if done else 0.0,
                      width)

    return draw

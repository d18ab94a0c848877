"""Where the flights of one PSO iteration run: local processes or a Dask scheduler.

* ``local`` (default): a :class:`concurrent.futures.ProcessPoolExecutor` with one
  process per core, forked after the rollout is compiled, so no worker compiles;
* ``local:N``: N processes; ``serial``: in this process (tests, debugging);
* ``dask://HOST:PORT`` (or ``tcp://HOST:PORT``): an existing dask.distributed
  scheduler (``pip install px4-smc[dask]``); the flight definition is broadcast
  once, each worker compiles the rollout on its first flight.

Every executor returns the same scores for the same particles: a flight is a
pure function of (controller, gains, prepared flight, noise seed).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Sequence

from .rollout import NoiseSpec, PreparedFlight, fly
from .score import breakdown_to_dict, pso_flight_score as score_flight, worst_score

__all__ = ["FlightJob", "evaluate_chunk", "sum_breakdowns", "make_executor", "SerialExecutor", "LocalExecutor", "DaskExecutor"]


@dataclass(frozen=True)
class FlightJob:
    """What every flight of a run shares.

    ``prep`` / ``duration`` is the first flight; ``more`` holds further (prep,
    duration) flights of the same particle. A particle's score is the sum of the
    eq. (45) scores of all its flights (:func:`sum_breakdowns`).
    """

    controller: str
    prep: PreparedFlight
    duration: float
    noise: NoiseSpec | None = None
    seed: int = 0
    weighting: str = "literal"
    more: tuple[tuple[PreparedFlight, float], ...] = ()

    @property
    def flights(self) -> tuple[tuple[PreparedFlight, float], ...]:
        return ((self.prep, self.duration), *self.more)


def _score_one(job: FlightJob, prep: PreparedFlight, duration: float, gk: tuple) -> dict[str, Any]:
    try:
        r = fly(prep, job.controller, tuple(gk), job.noise, job.seed)
        b = score_flight(r.t, r.state, r.setpoint, prep.scenario, r.diverged, duration, job.weighting)
    except (ArithmeticError, ValueError):
        b = worst_score()
    return breakdown_to_dict(b)


def sum_breakdowns(parts: Sequence[dict[str, Any]], names: Sequence[str]) -> dict[str, Any]:
    """The breakdown of a particle that flew several flights: totals and scores summed.

    ``criteria`` (the measured ITAE, Ts, OsUs) cannot be summed; each flight's
    full breakdown is kept under ``flights`` (flight name -> breakdown).
    """
    if len(parts) == 1:
        return parts[0]
    first = parts[0]
    return {
        "total": float(sum(p["total"] for p in parts)),
        "part_totals": {k: float(sum(p["part_totals"][k] for p in parts)) for k in first["part_totals"]},
        "scores": {k: {c: float(sum(p["scores"][k][c] for p in parts)) for c in first["scores"][k]}
                   for k in first["scores"]},
        "criteria": first["criteria"],
        "flights": dict(zip(names, parts)),
    }


def evaluate_chunk(job: FlightJob, gains: Sequence[tuple]) -> list[dict[str, Any]]:
    """Fly and score each packed gain tuple; a failing flight gets the worst score, never an exception."""
    names = [p.scenario.name for p, _ in job.flights]
    return [sum_breakdowns([_score_one(job, p, d, gk) for p, d in job.flights], names) for gk in gains]


def _chunks(items: Sequence[Any], n: int) -> list[list[Any]]:
    n = max(1, min(n, len(items)))
    k, r = divmod(len(items), n)
    out, i = [], 0
    for c in range(n):
        m = k + (1 if c < r else 0)
        out.append(list(items[i:i + m]))
        i += m
    return out


class SerialExecutor:
    """In this process."""

    name = "serial"
    workers = 1

    def __init__(self, job: FlightJob):
        self.job = job

    def map(self, gains: Sequence[tuple]) -> list[dict[str, Any]]:
        return evaluate_chunk(self.job, gains)

    def close(self) -> None:
        pass


_WORKER_JOB: FlightJob | None = None


def _init_worker(job: FlightJob) -> None:
    global _WORKER_JOB
    _WORKER_JOB = job


def _worker_chunk(gains: list[tuple]) -> list[dict[str, Any]]:
    assert _WORKER_JOB is not None
    return evaluate_chunk(_WORKER_JOB, gains)


class LocalExecutor:
    """One process per core (``workers``), forked after the rollout is compiled here."""

    def __init__(self, job: FlightJob, workers: int | None = None, warm: tuple | None = None):
        self.job = job
        self.workers = workers or cpu_count()
        self.name = f"local:{self.workers}"
        if warm is not None:
            warm_up(job, warm)  # compile here, before forking
        try:
            ctx = mp.get_context("fork")
        except ValueError:  # pragma: no cover - platforms without fork
            ctx = mp.get_context()
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                         initializer=_init_worker, initargs=(job,))

    def map(self, gains: Sequence[tuple]) -> list[dict[str, Any]]:
        parts = list(self._pool.map(_worker_chunk, _chunks(list(gains), self.workers)))
        return [r for p in parts for r in p]

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def cpu_count() -> int:
    """Cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1  # pragma: no cover


def warm_up(job: FlightJob, gains: tuple) -> None:
    """Compile the loop for this job's argument types with one control step of ``gains``."""
    from dataclasses import replace

    for prep, _ in job.flights:
        short = replace(prep, n_phys=min(prep.n_phys, prep.ratio))
        evaluate_chunk(FlightJob(job.controller, short, 0.0, job.noise, job.seed, job.weighting), [gains])


class DaskExecutor:
    """Flights on an existing dask.distributed scheduler."""

    def __init__(self, job: FlightJob, address: str, client: Any = None):
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("executor: dask:// needs dask.distributed (pip install 'px4-smc[dask]')") from None
        self.job = job
        self.address = address
        self._own = client is None
        self.client = client if client is not None else Client(address, timeout=30)
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.name = f"dask:{address} ({self.workers} threads)"
        self._job = self.client.scatter(job, broadcast=True)

    def map(self, gains: Sequence[tuple]) -> list[dict[str, Any]]:
        chunks = _chunks(list(gains), self.workers)
        futs = self.client.map(evaluate_chunk, [self._job] * len(chunks), chunks, pure=False)
        parts = self.client.gather(futs)
        return [r for p in parts for r in p]

    def close(self) -> None:
        if self._own:
            self.client.close()


def make_executor(spec: str, job: FlightJob, warm: tuple | None = None):
    """``local``, ``local:N``, ``serial`` or ``dask://HOST:PORT`` -> an executor with ``map`` and ``close``."""
    if spec == "serial":
        return SerialExecutor(job)
    if spec == "local" or spec.startswith("local:"):
        n = None
        if spec.startswith("local:"):
            try:
                n = int(spec.split(":", 1)[1])
            except ValueError:
                raise ValueError(f"executor: expected local:N with an integer N, got {spec!r}") from None
            if n < 1:
                raise ValueError(f"executor: expected local:N with N >= 1, got {spec!r}")
        return LocalExecutor(job, n, warm)
    if spec.startswith("dask://") or spec.startswith("tcp://"):
        addr = "tcp://" + spec.split("://", 1)[1]
        return DaskExecutor(job, addr)
    raise ValueError(f"executor: expected local, local:N, serial or dask://HOST:PORT, got {spec!r}")

"""Where the flights of one PSO iteration run: a compiled batch, local processes or a Dask scheduler.

* ``local`` (default): ``batch`` when numba is installed, else ``processes``;
* ``batch`` / ``batch:N``: the whole swarm of an iteration in one compiled call per flight
  (:func:`px4_smc.tuning.rollout.fly_batch`: one lane per particle, numba ``prange`` over
  one thread per core or N); this process scores one flight's lanes while the next flies;
* ``processes`` / ``local:N``: one Python-level job per flight on a
  :class:`concurrent.futures.ProcessPoolExecutor` of one process per core (or N),
  forked after the rollout is compiled, so no worker compiles;
* ``serial``: one flight after the other in this process (tests, debugging);
* ``dask://HOST:PORT`` (or ``tcp://HOST:PORT``): an existing dask.distributed
  scheduler (``pip install px4-smc[dask]``); the flight definition is broadcast
  once, each worker compiles the rollout on its first flight.

Every executor returns the same scores for the same particles: a flight is a
pure function of (controller, gains, prepared flight, noise seed).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections import deque
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, Sequence

from .rollout import FastResult, NoiseSpec, PreparedFlight, batch_available, batch_threads, fly, fly_batch
from .score import breakdown_to_dict, pso_flight_score, worst_score

__all__ = ["FlightJob", "evaluate_chunk", "sum_breakdowns", "make_executor", "SerialExecutor", "LocalExecutor",
           "BatchExecutor", "DaskExecutor"]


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
    #: For ``weighting="targets"``: the limits (:func:`px4_smc.scoring.parse_targets`), and the
    #: settling band of every weighting's Ts.
    targets: tuple = ()
    settling_band: float = 0.02

    @property
    def flights(self) -> tuple[tuple[PreparedFlight, float], ...]:
        return ((self.prep, self.duration), *self.more)


def _score_one(job: FlightJob, prep: PreparedFlight, duration: float, gk: tuple) -> dict[str, Any]:
    try:
        r = fly(prep, job.controller, tuple(gk), job.noise, job.seed)
    except (ArithmeticError, ValueError):
        return breakdown_to_dict(worst_score())
    return _score_result(job, prep, duration, r)


def _score_result(job: FlightJob, prep: PreparedFlight, duration: float, r: FastResult) -> dict[str, Any]:
    try:
        b = pso_flight_score(r.t, r.state, r.setpoint, prep.scenario, r.diverged, duration, job.weighting,
                             job.targets, job.settling_band)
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


def warm_up(job: FlightJob, gains: tuple, batch: bool = False) -> None:
    """Compile the loop for this job's argument types with one control step of ``gains``
    (``batch``: the loop of :func:`fly_batch`)."""
    for prep, _ in job.flights:
        short = replace(prep, n_phys=min(prep.n_phys, prep.ratio))
        if batch:
            fly_batch(short, job.controller, [tuple(gains)], job.noise, job.seed)
        else:
            evaluate_chunk(replace(job, prep=short, duration=0.0, more=()), [gains])


#: Lanes per compiled call: a 60 s flight records about 2 MB per lane.
MAX_LANES = 64


class BatchExecutor:
    """Each flight of an iteration flown for every particle in one compiled call (:func:`fly_batch`).

    The kernel runs (without the GIL) on a helper thread, ``threads`` numba threads wide,
    while this thread scores the lanes of the call before: the scores are the per-flight
    path's (:func:`evaluate_chunk`) to the last bit. A lane that raised inside the kernel is
    flown again on the per-flight path, which decides its score.
    """

    def __init__(self, job: FlightJob, threads: int | None = None, warm: tuple | None = None,
                 lanes: int = MAX_LANES):
        if lanes < 1:
            raise ValueError(f"executor: expected lanes >= 1, got {lanes!r}")
        self.job = job
        self.threads = batch_threads(threads or cpu_count())  # what numba will give (batch:8 on 2 cores: 2)
        self.lanes = int(lanes)
        self.workers = self.threads
        self.name = f"batch:{self.threads}"
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="px4-smc-batch")
        if warm is not None:
            warm_up(job, warm, batch=True)  # compile before the first iteration is timed

    def _fly(self, prep: PreparedFlight, gains: list[tuple]) -> list[FastResult | None]:
        return fly_batch(prep, self.job.controller, gains, self.job.noise, self.job.seed, self.threads)

    def map(self, gains: Sequence[tuple]) -> list[dict[str, Any]]:
        gains = [tuple(g) for g in gains]
        flights = self.job.flights
        names = [p.scenario.name for p, _ in flights]
        parts: list[list[dict[str, Any] | None]] = [[None] * len(flights) for _ in gains]
        calls = [(f, a, min(a + self.lanes, len(gains))) for f in range(len(flights))
                 for a in range(0, len(gains), self.lanes)]
        fut = self._pool.submit(self._fly, flights[calls[0][0]][0], gains[calls[0][1]:calls[0][2]]) if calls else None
        for c, (f, a, b) in enumerate(calls):
            results = fut.result()
            if c + 1 < len(calls):  # fly the next call while this thread scores this one
                nf, na, nb = calls[c + 1]
                fut = self._pool.submit(self._fly, flights[nf][0], gains[na:nb])
            prep, duration = flights[f]
            for i, r in zip(range(a, b), results):
                parts[i][f] = (_score_one(self.job, prep, duration, gains[i]) if r is None
                               else _score_result(self.job, prep, duration, r))
        return [sum_breakdowns(p, names) for p in parts]

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Flights on an existing dask.distributed scheduler."""

    #: About this many pieces of a map per worker thread, and this many in flight on each (:meth:`map`).
    PIECES_PER_SLOT = 8
    DEPTH = 2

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

    def slots(self) -> list[str]:
        """One entry per worker thread: the worker's address, repeated nthreads times (sorted, so every map
        asks its first pieces of the same slots in the same order)."""
        info = self.client.scheduler_info().get("workers", {})
        return [addr for addr, w in sorted(info.items()) for _ in range(max(1, int(w.get("nthreads", 1))))]

    def map(self, gains: Sequence[tuple]) -> list[dict[str, Any]]:
        """Score ``gains`` in pieces fed to the worker threads as they free up (results in ``gains``' order).

        One chunk per thread left the map waiting on the slowest chunk: flights cost what their gains
        make them (a diverging one stops early), and two halves of 480 random particles differed by
        10-20 % of CPU (bench_pso.py, 2 workers). So the swarm is cut into about :attr:`PIECES_PER_SLOT`
        pieces a thread, :attr:`DEPTH` of them in flight on each (one running, the next already
        there), and a thread that finishes a piece is asked for the next; a piece is asked of its
        thread's worker by address (with one task per thread the scheduler may otherwise queue two on
        one worker and leave another idle), loosely (allow_other_workers keeps it alive when its
        worker leaves). Every flight is a pure function of its gains, so the order pieces finish in
        changes nothing.
        """
        gains = list(gains)
        if not gains:
            return []
        slots = self.slots() or [None]
        size = max(1, -(-len(gains) // (len(slots) * self.PIECES_PER_SLOT)))
        pieces = deque(range(0, len(gains), size))
        out: list[Any] = [None] * len(gains)
        done = _as_completed(self.client)
        where: dict[Any, tuple[int, Any]] = {}

        def ask(slot: Any) -> None:
            i = pieces.popleft()
            fut = self.client.submit(evaluate_chunk, self._job, gains[i:i + size], pure=False,
                                     workers=[slot] if slot is not None else None, allow_other_workers=True)
            where[fut] = (i, slot)
            done.add(fut)

        for _ in range(self.DEPTH):
            for slot in slots:
                if pieces:
                    ask(slot)
        for fut in done:
            i, slot = where.pop(fut)
            part = fut.result()
            out[i:i + len(part)] = part
            if pieces:
                ask(slot)
        return out

    def close(self) -> None:
        if self._own:
            self.client.close()


def _as_completed(client: Any) -> Any:
    """An empty ``distributed.as_completed`` on ``client``'s loop (futures are added to it and come out as
    they finish); not the default client's, which a caller's own client need not be."""
    from distributed import as_completed

    return as_completed(loop=client.loop)


def _count(spec: str) -> int:
    try:
        n = int(spec.split(":", 1)[1])
    except ValueError:
        raise ValueError(f"executor: expected {spec.split(':', 1)[0]}:N with an integer N, got {spec!r}") from None
    if n < 1:
        raise ValueError(f"executor: expected {spec.split(':', 1)[0]}:N with N >= 1, got {spec!r}")
    return n


def make_executor(spec: str, job: FlightJob, warm: tuple | None = None):
    """``local``, ``batch[:N]``, ``processes``, ``local:N``, ``serial`` or ``dask://HOST:PORT`` -> an
    executor with ``map`` and ``close`` (module docstring)."""
    if spec == "serial":
        return SerialExecutor(job)
    if spec == "local":
        return BatchExecutor(job, None, warm) if batch_available() else LocalExecutor(job, None, warm)
    if spec == "batch" or spec.startswith("batch:"):
        if not batch_available():
            raise ValueError("executor: batch needs numba (pip install numba), or use processes")
        return BatchExecutor(job, _count(spec) if ":" in spec else None, warm)
    if spec == "processes":
        return LocalExecutor(job, None, warm)
    if spec.startswith("local:") or spec.startswith("processes:"):
        return LocalExecutor(job, _count(spec), warm)
    if spec.startswith("dask://") or spec.startswith("tcp://"):
        addr = "tcp://" + spec.split("://", 1)[1]
        return DaskExecutor(job, addr)
    raise ValueError(f"executor: expected local, batch, batch:N, processes, local:N, serial or dask://HOST:PORT, "
                     f"got {spec!r}")

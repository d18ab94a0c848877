"""Run a campaign: tasks on local processes or a Dask cluster, a journal that survives kill -9, outputs.

A task is one (sample, scenario): it flies every controller still missing for it. Each finished
task appends its rows to ``<out>/flights.jsonl`` (one JSON line per flight, flushed and fsynced);
``resume`` reads the journal back, drops a torn last line, and flies only the (sample, scenario,
controller) triples it lacks, so no flight is flown twice or lost. The results do not depend on
the executor or the order tasks finish in: rows are sorted by (sample, scenario, controller) and a
flight is a pure function of the spec and its sample index (:mod:`px4_smc.campaign.flight`).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from ..config import ConfigError
from ..io_util import atomic_write_text, progress_line
from .flight import fly_sample
from .spec import CampaignSpec

__all__ = ["JOURNAL", "SPEC_FILE", "CampaignRun", "run_campaign", "read_journal", "progress_bar"]

JOURNAL = "flights.jsonl"
SPEC_FILE = "spec.json"

Task = tuple[int, str, tuple[str, ...]]  # sample index, scenario, controller labels to fly


@dataclass
class CampaignRun:
    """A finished campaign: every row (sorted), and what this call flew."""

    spec: CampaignSpec
    rows: list[dict[str, Any]]
    flown: int  # flights flown by this call (the rest came from the journal)
    wall_s: float
    executor: str


def read_journal(path: Path) -> list[dict[str, Any]]:
    """The complete rows of a journal; a torn last line (killed mid-write) is cut off the file."""
    if not path.exists():
        return []
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data):  # the tail after the last newline was never finished
        with open(path, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
    rows = []
    for n, line in enumerate(data[:end].splitlines(), start=1):
        try:
            rows.append(json.loads(line))
        except ValueError:
            raise ConfigError(str(path), f"line {n}", "a JSON row written by px4-smc campaign") from None
    return rows


def _key(row: dict[str, Any]) -> tuple[int, str, str]:
    return int(row["sample"]), str(row["scenario"]), str(row["controller"])


def _tasks(spec: CampaignSpec, done: set[tuple[int, str, str]]) -> list[Task]:
    labels = tuple(e.label for e in spec.controllers)
    out = []
    for i in range(spec.samples):
        for sc in spec.scenarios:
            missing = tuple(c for c in labels if (i, sc, c) not in done)
            if missing:
                out.append((i, sc, missing))
    return out


def _json_row(row: dict[str, Any]) -> str:
    def clean(v: Any) -> Any:
        if isinstance(v, float) and v != v:
            return "nan"
        if isinstance(v, float) and v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return v

    return json.dumps({k: clean(v) for k, v in row.items()}, allow_nan=False)


def _decode(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (float(v) if v in ("nan", "inf", "-inf") else v) for k, v in row.items()}


def _run_task(spec: CampaignSpec, task: Task) -> list[dict[str, Any]]:
    i, sc, labels = task
    return fly_sample(spec, i, sc, labels)


_WORKER_SPEC: list[CampaignSpec] = []


def _init_worker(spec: CampaignSpec) -> None:
    _WORKER_SPEC[:] = [spec]


def _worker_task(task: Task) -> list[dict[str, Any]]:
    return _run_task(_WORKER_SPEC[0], task)


def _warm_up(spec: CampaignSpec) -> None:
    """Compile the rollout's loops here (one short flight per controller) so forked workers need not."""
    if spec.estimator == "ekf":
        return
    from dataclasses import replace

    short = replace(spec, duration=0.01, samples=1)
    fly_sample(short, 0, spec.scenarios[0])


def _local(spec: CampaignSpec, tasks: list[Task], workers: int) -> Iterable[list[dict[str, Any]]]:
    if workers == 1:
        for t in tasks:
            yield _run_task(spec, t)
        return
    _warm_up(spec)
    try:
        ctx = mp.get_context("fork")
    except ValueError:  # pragma: no cover - platforms without fork
        ctx = mp.get_context()
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(spec,)) as pool:
        pending = set()
        it = iter(tasks)
        try:
            for t in it:  # keep a few tasks per worker in flight, not the whole campaign in memory
                pending.add(pool.submit(_worker_task, t))
                if len(pending) >= 4 * workers:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in done:
                        yield f.result()
            for f in _as_done(pending):
                yield f.result()
        except BaseException:
            for f in pending:
                f.cancel()
            raise


def _as_done(pending):
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        yield from done


def _dask(spec: CampaignSpec, tasks: list[Task], address: str) -> Iterable[list[dict[str, Any]]]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ConfigError("--executor", "executor", "dask.distributed installed (pip install 'px4-smc[dask]')",
                          address) from None
    client = Client(address, timeout=30)
    try:
        sp = client.scatter(spec, broadcast=True)
        futs = client.map(_run_task, [sp] * len(tasks), tasks, pure=False)
        for fut in as_completed(futs):
            yield fut.result()
    finally:
        client.close()


def parse_executor(text: str) -> tuple[str, Any]:
    """``local`` / ``local:N`` / ``serial`` / ``dask://HOST:PORT`` -> (kind, workers or address)."""
    from ..tuning.executor import cpu_count

    if text == "serial":
        return "local", 1
    if text == "local":
        return "local", cpu_count()
    if text.startswith("local:"):
        try:
            n = int(text.split(":", 1)[1])
        except ValueError:
            n = 0
        if n < 1:
            raise ConfigError("--executor", "executor", "local:N with an integer N >= 1", text)
        return "local", n
    if text.startswith("dask://") or text.startswith("tcp://"):
        return "dask", "tcp://" + text.split("://", 1)[1]
    raise ConfigError("--executor", "executor", "local, local:N, serial or dask://HOST:PORT", text)


def run_campaign(spec: CampaignSpec, out: Path, executor: str = "local", resume: bool = False,
                 progress: Callable[[int, int, float], None] | None = None) -> CampaignRun:
    """Fly ``spec`` into ``out`` (journal + spec copy); returns every row, sorted.

    ``resume``: continue the campaign in ``out`` (its spec must be this one); without it ``out``
    must not hold a campaign already.
    """
    out = Path(out)
    kind, arg = parse_executor(executor)
    spec_path, journal = out / SPEC_FILE, out / JOURNAL
    plain = spec.to_json()
    if resume:
        if not spec_path.exists():
            raise ConfigError(str(out), "--resume", f"a campaign folder (with {SPEC_FILE}) to continue")
        try:
            old = json.loads(spec_path.read_text())
        except ValueError:
            raise ConfigError(str(spec_path), "", "the JSON spec px4-smc campaign wrote") from None
        for k in plain:
            if json.dumps(old.get(k), sort_keys=True) != json.dumps(plain[k], sort_keys=True):
                raise ConfigError(str(spec_path), k, f"the same {k} as this run (resume with the original spec)",
                                  old.get(k))
    elif spec_path.exists() or journal.exists():
        raise ConfigError(str(out), "--out", "a folder without a campaign (continue this one with --resume)")
    out.mkdir(parents=True, exist_ok=True)
    if not spec_path.exists():
        atomic_write_text(spec_path, json.dumps(plain, indent=2) + "\n")
    rows = [_decode(r) for r in read_journal(journal)]
    done = {_key(r) for r in rows}
    tasks = _tasks(spec, done)
    total = spec.samples * len(spec.scenarios) * len(spec.controllers)
    t0 = time.perf_counter()
    flown = 0
    stream = _local(spec, tasks, arg) if kind == "local" else _dask(spec, tasks, arg)
    name = f"local:{arg}" if kind == "local" else f"dask:{arg}"
    with open(journal, "a") as jf:
        if progress is not None:
            progress(len(done), total, 0.0)
        for task_rows in stream:
            jf.write("".join(_json_row(r) + "\n" for r in task_rows))
            jf.flush()
            os.fsync(jf.fileno())
            rows.extend(task_rows)
            flown += len(task_rows)
            if progress is not None:
                progress(len(done) + flown, total, time.perf_counter() - t0)
    rows.sort(key=_key)
    return CampaignRun(spec, rows, flown, time.perf_counter() - t0, name)


def progress_bar(stream=sys.stderr, width: int = 30) -> Callable[[int, int, float], None]:
    """A one-line progress bar (flights done / total, rate, ETA), redrawn in place."""
    start: list[int] = []

    def draw(done: int, total: int, elapsed: float) -> None:
        if not start:
            start.append(done)
        rate = (done - start[0]) / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        progress_line(stream, done, total, f"flights {rate:6.1f}/s", elapsed, eta, width)

    return draw

"""Particle swarm optimisation, eq. (44), maximising a score; seeded and deterministic.

    v_ij(k+1) = omega v_ij(k) + c1 r1 (Pbest_ij - x_ij(k)) + c2 r2 (Gbest_j - x_ij(k))
    x_ij(k+1) = x_ij(k) + lr v_ij(k+1)                                            (eq. 44)

with r1, r2 ~ U[0, 1] drawn per particle and dimension. Positions are clipped
to the search-space bounds after each move (the velocity is kept). Choices the
paper leaves open: the initial swarm is uniform in the bounds, the initial
velocity uniform in +-10 % of each range; ties keep the earlier best (lowest
particle index for Gbest). A search space may name a ``start`` point (section
2.4.1: the PID gains "judiciously selected in view of PX4 documentation"):
particle 0 of the initial swarm then sits there.

Iteration ``k`` (0 = the initial swarm) draws its random numbers from
``numpy.random.SeedSequence([seed, k])``, so a run resumed from the
checkpoint of iteration ``k`` continues exactly as an uninterrupted one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["PsoParams", "SwarmState", "init_swarm", "move_swarm", "update_bests"]


@dataclass(frozen=True)
class PsoParams:
    """Eq. (44) constants; section 2.4.2 values by default."""

    omega: float = 0.4
    c1: float = 0.5
    c2: float = 0.5
    lr: float = 0.5

    def __post_init__(self) -> None:
        if not 0.0 <= self.lr <= 1.0:
            raise ValueError("lr: expected 0 <= lr <= 1 (section 2.4.1)")


@dataclass
class SwarmState:
    """Everything needed to continue a run: positions, velocities and bests after iteration ``iteration``."""

    iteration: int
    x: np.ndarray  # (N, D)
    v: np.ndarray  # (N, D)
    score: np.ndarray  # (N,) score of x
    pbest: np.ndarray  # (N, D)
    pbest_score: np.ndarray  # (N,)
    gbest: np.ndarray  # (D,)
    gbest_score: float
    gbest_index: int
    history: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "iteration": self.iteration,
            "x": self.x.tolist(), "v": self.v.tolist(), "score": self.score.tolist(),
            "pbest": self.pbest.tolist(), "pbest_score": self.pbest_score.tolist(),
            "gbest": self.gbest.tolist(), "gbest_score": self.gbest_score, "gbest_index": self.gbest_index,
            "history": self.history,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "SwarmState":
        return cls(
            iteration=int(d["iteration"]),
            x=np.array(d["x"], dtype=float), v=np.array(d["v"], dtype=float),
            score=np.array(d["score"], dtype=float),
            pbest=np.array(d["pbest"], dtype=float), pbest_score=np.array(d["pbest_score"], dtype=float),
            gbest=np.array(d["gbest"], dtype=float), gbest_score=float(d["gbest_score"]),
            gbest_index=int(d["gbest_index"]), history=list(d.get("history", [])),
        )


def _rng(seed: int, iteration: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(iteration)]))


def init_swarm(n: int, low: np.ndarray, high: np.ndarray, seed: int, start: np.ndarray | None = None,
               ) -> tuple[np.ndarray, np.ndarray]:
    """Initial positions (uniform in the bounds) and velocities (uniform in +-10 % of the range).

    ``start`` (optional): particle 0 is placed there (clipped to the bounds); the
    random draws are the same with or without it.
    """
    rng = _rng(seed, 0)
    span = high - low
    x = low + rng.random((n, low.size)) * span
    v = (rng.random((n, low.size)) * 2.0 - 1.0) * 0.1 * span
    if start is not None:
        x[0] = np.minimum(np.maximum(np.asarray(start, dtype=float), low), high)
    return x, v


def move_swarm(state: SwarmState, params: PsoParams, low: np.ndarray, high: np.ndarray, seed: int,
               ) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (44): the positions and velocities of iteration ``state.iteration + 1``."""
    rng = _rng(seed, state.iteration + 1)
    r1 = rng.random(state.x.shape)
    r2 = rng.random(state.x.shape)
    v = (params.omega * state.v + params.c1 * r1 * (state.pbest - state.x)
         + params.c2 * r2 * (state.gbest[None, :] - state.x))
    x = np.minimum(np.maximum(state.x + params.lr * v, low), high)
    return x, v


def update_bests(iteration: int, x: np.ndarray, v: np.ndarray, score: np.ndarray,
                 prev: SwarmState | None) -> SwarmState:
    """Personal and global bests after scoring ``x`` (a strictly better score replaces a best)."""
    score = np.asarray(score, dtype=float)
    if prev is None:
        pbest, pbest_score = x.copy(), score.copy()
        history: list[dict[str, Any]] = []
    else:
        better = score > prev.pbest_score
        pbest = np.where(better[:, None], x, prev.pbest)
        pbest_score = np.where(better, score, prev.pbest_score)
        history = list(prev.history)
    gi = int(np.argmax(pbest_score))  # first index on ties
    return SwarmState(iteration, x, v, score, pbest, pbest_score, pbest[gi].copy(), float(pbest_score[gi]),
                      gi, history)

"""The PSO score of a flight: eq. (45) via :mod:`px4_smc.metrics` on the step axes of a scenario.

ITAE, Ts and OsUs per part (x+y, z, yaw) from :func:`px4_smc.scoring.step_metrics`
(the axes that step and when by :func:`px4_smc.scoring.step_axes`, the same rule as the
``--json`` metrics; yaw in degrees, see docs/metrics.md; an axis that does not step has no
criteria, which score 0), scored with the Table 6 sigmas by
:func:`px4_smc.metrics.pso_score`. A diverged flight, or one whose metrics
cannot be computed, gets the worst score (0, every criterion NaN): never a
crash, never a NaN total.

One rule beyond :mod:`px4_smc.metrics`: an axis that never reaches 90 % of its
step (rise time infinite) has its OsUs counted as failed too. Taken literally,
a vehicle that never leaves the ground has 0 % overshoot and undershoot and
would collect the largest single score of Table 6 (OsUs_z, sigma 0.5: 79.8 of
about 115) for doing nothing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..metrics import CRITERIA, PARTS, ScoreBreakdown, ScoreSigmas, normal_score, pso_score, score_criteria
from ..scenarios import Scenario
from ..scoring import step_metrics

__all__ = ["WEIGHTINGS", "weighted_score", "pso_flight_score", "worst_score", "breakdown_to_dict"]


#: ``literal``: eq. (45) as printed, summed (:func:`px4_smc.metrics.pso_score`); each criterion's
#: maximum is 100 / (sigma sqrt(2 pi)), so OsUs_z (sigma 0.5, max 79.8) outweighs the whole x+y part
#: (max 6.5). ``normalized``: the same normal curves with the 1 / (sigma sqrt(2 pi)) factor dropped,
#: every criterion 0..100, total 0..900 (see docs/paper-deviations.md, "PSO tuning").
WEIGHTINGS = ("literal", "normalized")


def weighted_score(criteria: dict, weighting: str = "literal") -> ScoreBreakdown:
    """Eq. (45) of per-part criteria with the chosen weighting (:data:`WEIGHTINGS`)."""
    if weighting == "literal":
        return pso_score(criteria)
    if weighting != "normalized":
        raise ValueError(f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    sig = ScoreSigmas()
    scores, totals, crit = {}, {}, {}
    for part in PARTS:
        scores[part], crit[part] = {}, {}
        for c in CRITERIA:
            v = criteria.get(part, {}).get(c, math.nan)
            v = math.nan if v is None else float(v)
            sigma = sig.sigma(part, c)
            crit[part][c] = v
            scores[part][c] = float(normal_score(v, sigma)) * sigma * math.sqrt(2.0 * math.pi)
        totals[part] = float(sum(scores[part].values()))
    return ScoreBreakdown(scores=scores, part_totals=totals, total=float(sum(totals.values())), criteria=crit)


def worst_score() -> ScoreBreakdown:
    """The score of a failed flight: every criterion NaN, every score 0."""
    return pso_score({p: {c: math.nan for c in CRITERIA} for p in PARTS})


def pso_flight_score(t: np.ndarray, state: np.ndarray, setpoint: np.ndarray, scenario: Scenario,
                     diverged: bool, duration: float | None = None, weighting: str = "literal") -> ScoreBreakdown:
    """Eq. (45) of one flight; the worst score when it diverged or stopped early.

    Parameters
    ----------
    t, state, setpoint : numpy.ndarray
        As :class:`px4_smc.tuning.rollout.FastResult` or :class:`px4_smc.simulate.SimResult`.
    scenario : Scenario
        For the step times of the axes.
    diverged : bool
        The rollout's verdict.
    duration : float, optional
        Expected length (s); a shorter record counts as failed.
    weighting : str
        ``literal`` or ``normalized`` (:data:`WEIGHTINGS`).
    """
    if diverged or t.size < 2 or not np.all(np.isfinite(state)):
        return worst_score()
    if duration is not None and t[-1] < duration - 0.5:
        return worst_score()
    try:
        m = step_metrics(scenario, t, state[:, 0:3], state[:, 8], setpoint)
        for axis in m.values():
            if axis.get("rise_time_s") is None:  # never reached 90 %: no over- or undershoot to speak of
                axis["overshoot_pct"] = axis["undershoot_pct"] = None
        b = weighted_score(score_criteria(*(m.get(ax, {}) for ax in ("x", "y", "z", "yaw"))), weighting)
    except (ValueError, FloatingPointError, ZeroDivisionError):
        return worst_score()
    if not math.isfinite(b.total):
        return worst_score()
    return b


def breakdown_to_dict(b: ScoreBreakdown) -> dict[str, Any]:
    """A ScoreBreakdown as plain JSON-able data (NaN criteria as None)."""
    def num(v: float):
        return float(v) if math.isfinite(v) else None

    return {
        "total": float(b.total),
        "part_totals": {p: float(v) for p, v in b.part_totals.items()},
        "scores": {p: {c: float(v) for c, v in d.items()} for p, d in b.scores.items()},
        "criteria": {p: {c: num(v) for c, v in d.items()} for p, d in b.criteria.items()},
    }

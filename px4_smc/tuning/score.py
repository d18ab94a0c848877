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
from ..scoring import Targets, step_metrics, target_ratios

__all__ = ["WEIGHTINGS", "TARGET_RATIO_CAP", "weighted_score", "targets_score", "pso_flight_score", "worst_score",
           "breakdown_to_dict"]


#: ``literal``: eq. (45) as printed, summed (:func:`px4_smc.metrics.pso_score`); each criterion's
#: maximum is 100 / (sigma sqrt(2 pi)), so OsUs_z (sigma 0.5, max 79.8) outweighs the whole x+y part
#: (max 6.5). ``normalized``: the same normal curves with the 1 / (sigma sqrt(2 pi)) factor dropped,
#: every criterion 0..100, total 0..900 (see docs/paper-deviations.md, "PSO tuning"). ``targets``:
#: not eq. (45) but the targets met (:func:`targets_score`), for tuning against a specification.
WEIGHTINGS = ("literal", "normalized", "targets")
#: A target's ratio (measured / limit) counts up to this: a never-settled axis scores as 3x its limit.
TARGET_RATIO_CAP = 3.0
_PART = {"x": "xy", "y": "xy", "z": "z", "yaw": "yaw"}
_CRIT = {"settling_time_s": "ts", "overshoot_pct": "osus"}


def targets_score(axes: dict, targets: Targets, cap: float = TARGET_RATIO_CAP) -> ScoreBreakdown:
    """The score of a flight against ``targets``: 200 per target met, less the distance to it.

    Each target (axis, metric, limit) with ratio ``r`` = measured / limit
    (:func:`px4_smc.scoring.target_ratios`: never reached = inf) scores
    ``100 (1 - min(r, cap) / cap) + 100 [r <= 1]``: the step counts the targets met (what a
    campaign reports), the slope keeps the swarm moving toward a target not yet met and rewards
    margin on one that is. Scores go into the eq. (45) breakdown's shape (x and y into ``xy``,
    Ts into ``ts``, overshoot into ``osus``; ``itae`` scores 0), ``criteria`` holding the ratios.
    """
    scores = {p: {c: 0.0 for c in CRITERIA} for p in PARTS}
    crit = {p: {c: math.nan for c in CRITERIA} for p in PARTS}
    for ax, key, r in target_ratios(axes, targets):
        part, c = _PART[ax], _CRIT[key]
        scores[part][c] += 100.0 * (1.0 - min(r, cap) / cap) + (100.0 if r <= 1.0 else 0.0)
        crit[part][c] = r if math.isnan(crit[part][c]) else max(crit[part][c], r)
    totals = {p: float(sum(scores[p].values())) for p in PARTS}
    return ScoreBreakdown(scores=scores, part_totals=totals, total=float(sum(totals.values())), criteria=crit)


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
                     diverged: bool, duration: float | None = None, weighting: str = "literal",
                     targets: Targets = (), settling_band: float = 0.02) -> ScoreBreakdown:
    """Eq. (45) of one flight (or its targets score); the worst score when it diverged or stopped early.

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
        ``literal``, ``normalized`` or ``targets`` (:data:`WEIGHTINGS`).
    targets : tuple
        For ``targets``: :func:`px4_smc.scoring.parse_targets`'s limits.
    settling_band : float
        The settling time's band, a share of the step (eq. 45's Ts and the targets' alike).
    """
    if diverged or t.size < 2 or not np.all(np.isfinite(state)):
        return worst_score()
    if duration is not None and t[-1] < duration - 0.5:
        return worst_score()
    try:
        m = step_metrics(scenario, t, state[:, 0:3], state[:, 8], setpoint, settling_band)
        if weighting == "targets":
            return targets_score(m, targets)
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

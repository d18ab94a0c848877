"""Tuning of the estimator (not a paper table: the paper used PX4's EKF2 defaults).

The noise figures are what the filter *assumes*; by default they are Table 1's
(:meth:`EstimatorParams.from_sensors`), with floors where Table 1 gives zero.
"""

from __future__ import annotations

from ..params import EstimatorParams

__all__ = ["EstimatorParams"]

"""Segmentation of a flight: armed intervals, modes, setpoint steps and continuous references.

Pure functions on numpy series (no I/O). Times are in s on one time base (the
caller's: s since the log start for PX4 logs, scenario time for the node's
logs); positions in m, angles in rad.

A reference series is cut at every *jump*: a change between two consecutive
samples larger than ``threshold``. Each piece between jumps is

* a **step** when it starts with a jump and the reference then stays within
  ``hold_tol`` (a fraction of the jump) of its new value for at least
  ``min_hold_s``: scored with the step metrics (Mp, Ts, Tr, IAE, ...);
* a **continuous** reference otherwise (a hold before the first step, a ramp,
  the flower trajectory, a jump followed by motion): scored with tracking-error
  statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Interval",
    "Step",
    "Piece",
    "ReferenceSegments",
    "armed_intervals",
    "mode_intervals",
    "intersect",
    "segment_reference",
    "zoh",
]


@dataclass(frozen=True)
class Interval:
    """A time interval ``[t0, t1]`` [s] with a label (e.g. a mode name, ``armed``)."""

    t0: float
    t1: float
    label: str = ""

    @property
    def duration(self) -> float:
        """``t1 - t0`` [s]."""
        return self.t1 - self.t0


@dataclass(frozen=True)
class Step:
    """A step found in a reference series.

    Attributes
    ----------
    t : float
        Time of the first sample at the new value [s].
    before, after : float
        Reference just before and after the jump [unit of the series].
    t_end : float
        End of the hold that follows [s] (next jump or end of the series).
    """

    t: float
    before: float
    after: float
    t_end: float

    @property
    def size(self) -> float:
        """``after - before`` [unit of the series]."""
        return self.after - self.before


@dataclass(frozen=True)
class Piece:
    """A stretch of a reference between jumps: sample indices ``[i0, i1)`` and times [s]."""

    i0: int
    i1: int
    t0: float
    t1: float
    kind: str  # "step" or "continuous"


@dataclass(frozen=True)
class ReferenceSegments:
    """Steps and continuous pieces of one reference series."""

    steps: tuple[Step, ...]
    pieces: tuple[Piece, ...]

    @property
    def continuous(self) -> tuple[Piece, ...]:
        """The pieces scored as continuous references."""
        return tuple(p for p in self.pieces if p.kind == "continuous")


def zoh(t_src: np.ndarray, y_src: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Zero-order hold of ``y_src`` (sampled at ``t_src`` [s]) at times ``t`` [s].

    The value at ``t`` is the last source sample at or before ``t``; before the
    first source sample it is NaN. ``y_src`` may be (N,) or (N, k).
    """
    t_src = np.asarray(t_src, dtype=float)
    y_src = np.asarray(y_src, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = (len(t),) + y_src.shape[1:]
    out = np.full(shape, np.nan)
    if len(t_src) == 0 or len(t) == 0:
        return out
    k = np.searchsorted(t_src, t, side="right") - 1
    ok = k >= 0
    out[ok] = y_src[k[ok]]
    return out


def armed_intervals(t: np.ndarray, armed: np.ndarray, t_end: float) -> tuple[Interval, ...]:
    """Intervals during which ``armed`` holds.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times of the status samples [s], non-decreasing.
    armed : ndarray of bool, shape (N,)
    t_end : float
        End of the log [s]: an interval still open at the last sample ends here.

    Returns
    -------
    tuple of Interval
        Labelled ``armed``; an interval that is already armed at the first
        sample starts there (the log does not say when the vehicle armed).
    """
    t = np.asarray(t, dtype=float)
    armed = np.asarray(armed, dtype=bool)
    out: list[Interval] = []
    start = None
    for ti, a in zip(t, armed):
        if a and start is None:
            start = float(ti)
        elif not a and start is not None:
            out.append(Interval(start, float(ti), "armed"))
            start = None
    if start is not None:
        out.append(Interval(start, max(start, float(t_end)), "armed"))
    return tuple(out)


def mode_intervals(changes: tuple[tuple[float, str], ...], t_end: float) -> tuple[Interval, ...]:
    """``(t, mode name)`` changes (first = initial mode) -> intervals labelled with the mode."""
    out = []
    for i, (t0, name) in enumerate(changes):
        t1 = changes[i + 1][0] if i + 1 < len(changes) else max(float(t0), float(t_end))
        out.append(Interval(float(t0), float(t1), name))
    return tuple(out)


def intersect(a: tuple[Interval, ...], t0: float, t1: float) -> tuple[Interval, ...]:
    """The parts of intervals ``a`` inside ``[t0, t1]`` (empty parts dropped)."""
    out = []
    for iv in a:
        lo, hi = max(iv.t0, t0), min(iv.t1, t1)
        if hi > lo:
            out.append(Interval(lo, hi, iv.label))
    return tuple(out)


def segment_reference(t: np.ndarray, ref: np.ndarray, threshold: float, *, hold_tol: float = 0.02,
                      min_hold_s: float = 1.0) -> ReferenceSegments:
    """Cut a reference series at its jumps and classify the pieces (see the module docstring).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times [s], non-decreasing.
    ref : ndarray, shape (N,)
        Reference [m or rad]; non-finite samples are treated as gaps (no jump
        is detected across them; a piece that contains one is continuous).
    threshold : float
        Smallest change between consecutive samples that counts as a jump
        [unit of ``ref``], > 0.
    hold_tol : float, optional
        A step's hold: every later sample of the piece within
        ``hold_tol * |jump|`` of the value after the jump [-]. Default 2 %
        (the settling band).
    min_hold_s : float, optional
        Shortest hold for a step to be scored [s]. Default 1.

    Returns
    -------
    ReferenceSegments
    """
    t = np.asarray(t, dtype=float)
    ref = np.asarray(ref, dtype=float)
    n = len(t)
    if n == 0:
        return ReferenceSegments((), ())
    with np.errstate(invalid="ignore"):
        d = np.abs(np.diff(ref))
        jumps = np.flatnonzero(np.isfinite(d) & (d > threshold)) + 1
    bounds = [0, *jumps.tolist(), n]
    steps: list[Step] = []
    pieces: list[Piece] = []
    for k in range(len(bounds) - 1):
        i0, i1 = bounds[k], bounds[k + 1]
        t0 = float(t[i0])
        t1 = float(t[i1]) if i1 < n else float(t[-1])
        kind = "continuous"
        if i0 > 0:
            before, after = float(ref[i0 - 1]), float(ref[i0])
            seg = ref[i0:i1]
            with np.errstate(invalid="ignore"):
                held = bool(np.all(np.isfinite(seg)) and np.all(np.abs(seg - after) <= hold_tol * abs(after - before)))
            if held and t1 - t0 >= min_hold_s:
                kind = "step"
                steps.append(Step(t0, before, after, t1))
        pieces.append(Piece(i0, i1, t0, t1, kind))
    return ReferenceSegments(tuple(steps), tuple(pieces))

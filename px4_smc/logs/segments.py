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

Pieces also end at *breaks* (mode changes, disarm, the ends of the scored window)
and at gaps (non-finite samples): a hold that runs on into AUTO_LAND, whose
setpoint drifts, is still a step, and no jump is seen across a break or a gap.
The first finite sample after a gap or a break has no reference sample before
it; it is a step from where the vehicle was (its estimate, ``flown``) when the
vehicle was holding there: PX4 logs NaN setpoints until OFFBOARD takes over,
and the first finite one (the climb from the ground) is the step.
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
    from_estimate: bool = False  # after a gap or break: ``before`` is the vehicle's estimate, not a setpoint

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


def zoh(t_src: np.ndarray, y_src: np.ndarray, t: np.ndarray, max_age: float | None = None) -> np.ndarray:
    """Zero-order hold of ``y_src`` (sampled at ``t_src`` [s]) at times ``t`` [s].

    The value at ``t`` is the last source sample at or before ``t``; before the
    first source sample it is NaN, and so it is where that sample is older than
    ``max_age`` [s] (a topic that stopped being published: PX4 logs no position
    setpoint while an offboard attitude controller flies, and holding the last
    one from before would score the flight against a stale setpoint).
    ``y_src`` may be (N,) or (N, k).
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
    if max_age is not None:
        ok[ok] = t[ok] - t_src[k[ok]] <= max_age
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
                      min_hold_s: float = 1.0, breaks: tuple[float, ...] | np.ndarray = (),
                      flown: np.ndarray | None = None) -> ReferenceSegments:
    """Cut a reference series at its jumps, breaks and gaps and classify the pieces (module docstring).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times [s], non-decreasing.
    ref : ndarray, shape (N,)
        Reference [m or rad]; non-finite samples are gaps: they belong to no
        piece, and no jump is detected across them.
    threshold : float
        Smallest change between consecutive samples that counts as a jump
        [unit of ``ref``], > 0.
    hold_tol : float, optional
        A step's hold: every later sample of the piece within
        ``hold_tol * |jump|`` of the value after the jump [-]. Default 2 %
        (the settling band).
    min_hold_s : float, optional
        Shortest hold for a step to be scored [s]. Default 1.
    breaks : sequence of float, optional
        Times [s] at which pieces end (mode changes, disarm): the first sample
        at or after a break starts a new piece, as after a gap.
    flown : ndarray, shape (N,), optional
        The vehicle's estimate at ``t`` [unit of ``ref``]. With it, the first
        finite sample after a gap or break (or the first of the series) is a
        step from ``flown`` there when it differs from it by more than
        ``threshold``, the estimate stayed within ``hold_tol * |jump|`` of its
        value over the ``min_hold_s`` before (the vehicle was holding there;
        that look-back may reach over the gap), and the hold after it holds.

    Returns
    -------
    ReferenceSegments
    """
    t = np.asarray(t, dtype=float)
    ref = np.asarray(ref, dtype=float)
    n = len(t)
    if n == 0:
        return ReferenceSegments((), ())
    fin = np.isfinite(ref)
    # a new run starts at every finite sample whose predecessor is a gap or lies before a break
    starts = fin.copy()  # True where a run begins: the first sample, or a finite one after a gap
    starts[1:] = fin[1:] & ~fin[:-1]
    br = np.sort(np.asarray(breaks, dtype=float).ravel())
    if br.size and n > 1:
        k = np.searchsorted(br, t, side="right")  # breaks at or before each sample
        starts[1:] |= fin[1:] & (k[1:] != k[:-1])
    with np.errstate(invalid="ignore"):
        d = np.abs(np.diff(ref))
        jump = np.zeros(n, dtype=bool)
        jump[1:] = np.isfinite(d) & (d > threshold)
    jump &= ~starts
    steps: list[Step] = []
    pieces: list[Piece] = []
    i = 0
    while i < n:
        if not fin[i]:
            i += 1
            continue
        j = i + 1  # the piece is [i, j): up to the next jump, start or gap
        while j < n and fin[j] and not jump[j] and not starts[j]:
            j += 1
        t0 = float(t[i])
        t1 = float(t[j]) if j < n else float(t[-1])
        seg = ref[i:j]
        after = float(ref[i])
        before = None
        from_est = False
        if jump[i]:
            before = float(ref[i - 1])
        elif flown is not None:
            before = _holding_estimate(t, np.asarray(flown, dtype=float), i, after, threshold, hold_tol, min_hold_s)
            from_est = before is not None
        kind = "continuous"
        if before is not None:
            with np.errstate(invalid="ignore"):
                held = bool(np.all(np.abs(seg - after) <= hold_tol * abs(after - before)))
            if held and t1 - t0 >= min_hold_s:
                kind = "step"
                steps.append(Step(t0, before, after, t1, from_est))
        pieces.append(Piece(i, j, t0, t1, kind))
        i = j
    return ReferenceSegments(tuple(steps), tuple(pieces))


def _holding_estimate(t, flown, i, after, threshold, hold_tol, min_hold_s) -> float | None:
    """The estimate at sample ``i`` when the vehicle held there over the ``min_hold_s`` before, else None.

    None also when it is within ``threshold`` of the new reference (no step) or
    the look-back is not covered by samples.
    """
    y0 = flown[i]
    if not (np.isfinite(y0) and abs(after - y0) > threshold):
        return None
    lo = int(np.searchsorted(t, t[i] - min_hold_s, side="left"))
    if t[i] - t[lo] < 0.9 * min_hold_s:  # the estimate does not reach back far enough to say
        return None
    w = flown[lo:i + 1]
    if not np.all(np.isfinite(w)) or np.max(np.abs(w - y0)) > hold_tol * abs(after - y0):
        return None
    return float(y0)

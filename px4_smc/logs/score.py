"""Score a flight log with the metrics of ``px4-smc simulate`` (the core of ``px4-smc replay``).

:func:`flight_series` reduces a :class:`~px4_smc.logs.reader.Flight` (a PX4 log,
a log of the fake vehicle, or one the offboard node wrote) to the series the
metrics need; :func:`score_log` segments it (:mod:`px4_smc.logs.segments`) and
returns the ``px4-smc simulate --json`` schema::

    {"scenario": <log file stem>, "controller": ..., "seed": null,
     "axes": {...}, "extras": {...}}

Axes (short names so that :func:`px4_smc.scoring.format_table` keeps its columns):

=============  ==============================================================
``x y z yaw``  step metrics (Mp, Ts, Tr, IAE, ITAE, ISE, ITSE; as ``simulate``)
               of the first step found in the position setpoint on that axis;
               later steps are ``x2``, ``x3``, ...
``x~ .. yaw~`` tracking-error statistics (``err_min`` .. ``err_p95``) and error
               integrals over the continuous stretches of the position reference
``att_r``,     attitude-setpoint tracking: vehicle attitude minus
``att_p``,     ``vehicle_attitude_setpoint`` (roll, pitch, yaw), wrapped to
``att_y``      +-180 deg
``roll``,      step metrics of steps found in the attitude setpoint series
``pitch``,
``hdg``
=============  ==============================================================

Units: positions m, angles deg (as ``simulate`` scores yaw), times s on the log's
time base: s since the log start for PX4 logs, scenario time for the node's logs
(``extras.time_base``), so ITAE weights by time since the start of the run as in
``simulate``. Everything is scored inside the armed intervals (from ``vehicle_status``:
PX4's, or the node's record of the autopilot's HEARTBEAT; a log without it is scored
whole) intersected with ``[t_from, t_to]``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import metrics
from .node_log import topic_name
from .reader import Flight
from .segments import Interval, armed_intervals, intersect, mode_intervals, segment_reference, zoh

__all__ = [
    "ScoreOptions",
    "FlightSeries",
    "flight_series",
    "score_log",
    "compare_scored",
    "found_lines",
    "table_view",
    "json_safe",
]


_POS_AXES = ("x", "y", "z", "yaw")
_ATT_AXES = (("att_r", "roll"), ("att_p", "pitch"), ("att_y", "hdg"))


@dataclass(frozen=True)
class ScoreOptions:
    """How a log is segmented and scored.

    Attributes
    ----------
    t_from, t_to : float or None
        Scored window [s, on the log's time base]; None = the whole log.
    position_threshold : float
        A position setpoint jump larger than this is a step [m].
    angle_threshold_deg : float
        A yaw or attitude setpoint jump larger than this is a step [deg].
    min_hold_s : float
        Shortest hold after a jump for it to be scored as a step [s].
    setpoint_max_age_s : float
        A setpoint sample is held (zero-order) at most this long, or ten of the
        topic's median sample intervals if longer [s]; beyond it the setpoint
        is a gap (the topic stopped being published).
    """

    t_from: float | None = None
    t_to: float | None = None
    position_threshold: float = 0.2
    angle_threshold_deg: float = 5.0
    min_hold_s: float = 1.0
    setpoint_max_age_s: float = 1.0


@dataclass(frozen=True, eq=False)
class FlightSeries:
    """The series of one log that the metrics use (one time base, see the module docstring).

    Attributes
    ----------
    name : str
        Log file stem (the ``scenario`` of the scored schema).
    source : {"px4", "node"}
        A PX4-layout log (PX4, the fake vehicle) or one the offboard node wrote.
    time_base : str
        What t = 0 is.
    t_offset : float
        Add to a time since the log start to get the time base [s].
    pos_t, pos, yaw : ndarray
        Flown position (N, 3) [m, NED] and yaw (N,) [rad] at pos_t [s]; None if absent.
    att_t, att : ndarray
        Attitude (M, 3) roll, pitch, yaw [rad] at att_t [s]; None if absent.
    psp_t, psp : ndarray
        Position setpoint (K, 4): x, y, z [m], yaw [rad] at psp_t [s]; None if absent.
    asp_t, asp : ndarray
        Attitude setpoint (L, 3) roll, pitch, yaw [rad] at asp_t [s]; None if absent.
    armed : tuple of Interval or None
        Armed intervals; None when the log does not say (no vehicle_status).
    modes : tuple of Interval
        nav_state intervals, labelled with the mode name.
    events : tuple of (float, str)
        Commander and node messages [s, text].
    duration : float
        End of the log on the time base [s].
    notes : tuple of str
        What is missing or was not read.
    """

    name: str
    source: str
    time_base: str
    t_offset: float
    pos_t: np.ndarray | None
    pos: np.ndarray | None
    yaw: np.ndarray | None
    att_t: np.ndarray | None
    att: np.ndarray | None
    psp_t: np.ndarray | None
    psp: np.ndarray | None
    asp_t: np.ndarray | None
    asp: np.ndarray | None
    armed: tuple[Interval, ...] | None
    modes: tuple[Interval, ...]
    events: tuple[tuple[float, str], ...]
    duration: float
    start: float
    info: dict[str, Any] = field(default_factory=dict)
    partial: bool = False
    notes: tuple[str, ...] = ()


def _sorted(t, *ys):
    """Drop non-finite times and sort by time (a corrupted log may hold either)."""
    t = np.asarray(t, dtype=float)
    ok = np.isfinite(t)
    order = np.argsort(t[ok], kind="stable")
    return (t[ok][order], *(np.asarray(y, dtype=float)[ok][order] for y in ys))


def _col(ts, name):
    v = ts.fields.get(name)
    return None if v is None else np.asarray(v, dtype=float)


def flight_series(flight: Flight) -> FlightSeries:
    """Reduce a Flight (read with ``extra_topics=NODE_TOPICS``) to the scored series.

    A log of the offboard node (``offboard_*`` topics) is read from the law's
    double-precision inputs and outputs (``offboard_law_io``) when present,
    else from ``offboard_estimate`` / ``offboard_reference`` /
    ``offboard_attitude_target`` (float32); its time base is the scenario's.
    Any other log is read from PX4's topics.
    """
    name = os.path.splitext(os.path.basename(flight.path))[0]
    notes = [n for n in flight.notes if not n.startswith("extra topic: offboard_")]
    io, est, ref, tgt = (flight.extra.get((topic_name(k), 0)) for k in ("io", "est", "sp", "att"))
    events = tuple((m.t, m.text) for m in flight.messages
                   if m.text.startswith("[commander]") or flight.info.get("sys_name") == "px4-smc offboard node")
    if io is not None or est is not None:
        # the node logs its own topics only: PX4's are absent by design, not missing
        notes = [n for n in notes if not (n.endswith(" not in log") or n.endswith("(no arming or mode changes)"))]
        return _node_series(flight, name, io, est, ref, tgt, events, notes)
    pos_t = pos = yaw = att_t = att = psp_t = psp = asp_t = asp = None
    if flight.local_position is not None:
        lp = flight.local_position
        pos_t, x, y, z = _sorted(lp.t, lp.x, lp.y, lp.z)
        pos = np.column_stack([x, y, z])
    if flight.attitude is not None:
        a = flight.attitude
        att_t, r, p, w = _sorted(a.t, a.roll, a.pitch, a.yaw)
        att = np.column_stack([r, p, w])
        if pos_t is not None:
            yaw = zoh(att_t, w, pos_t)
    elif pos_t is not None:
        yaw = np.full(len(pos_t), np.nan)
    if flight.position_setpoint is not None:
        s = flight.position_setpoint
        psp_t, x, y, z, w = _sorted(s.t, s.x, s.y, s.z, s.yaw)
        psp = np.column_stack([x, y, z, w])
    if flight.attitude_setpoint is not None:
        s = flight.attitude_setpoint
        asp_t, r, p, w = _sorted(s.t, s.roll, s.pitch, s.yaw)
        asp = np.column_stack([r, p, w])
    armed = None
    if flight.status is not None and len(flight.status.t):
        st_t, st_a = _sorted(flight.status.t, flight.status.armed)
        armed = armed_intervals(st_t, st_a.astype(bool), flight.duration)
    modes = mode_intervals(tuple((c.t, c.name) for c in flight.mode_changes), flight.duration)
    start = min([float(s[0]) for s in (pos_t, att_t, psp_t, asp_t) if s is not None and len(s)] or [0.0])
    return FlightSeries(name, "px4", "s since the log start (ULog header timestamp)", 0.0, pos_t, pos, yaw,
                        att_t, att, psp_t, psp, asp_t, asp, armed, modes, events, flight.duration, start,
                        dict(flight.info), flight.partial, tuple(notes))


def _node_series(flight, name, io, est, ref, tgt, events, notes) -> FlightSeries:
    if io is not None and flight.info.get("delay_compensation", "off") != "off" and est is not None:
        # offboard_law_io holds the state the law ran on: predicted over the link's round trip
        notes.append("delay compensation: offboard_law_io holds predicted states; scored from offboard_estimate")
        io = None
    if io is not None:
        t_log = io.t
        keys = ("t", "x", "y", "z", "roll", "pitch", "yaw", "sp_x", "sp_y", "sp_z", "sp_yaw",
                "roll_d", "pitch_d", "yaw_d")
        cols = [_col(io, k) for k in keys]
        if any(c is None for c in cols):
            notes.append("offboard_law_io: fields missing; read from the float32 topics instead")
            io = None
    if io is not None:
        t_log, tv, x, y, z, r, p, w, sx, sy, sz, sw, rd, pd, wd = _sorted(t_log, *cols)
        ts = tv - tv[0] if len(tv) else tv  # the node's scenario time: t - t0, in double
        source = "offboard_law_io (double)"
    elif est is None:
        notes.append("offboard node log without usable offboard_law_io or offboard_estimate: nothing to score")
        return FlightSeries(name, "node", "s since the node's first control step (scenario time)", 0.0, None, None,
                            None, None, None, None, None, None, None, None, (), events, 0.0, 0.0,
                            dict(flight.info), flight.partial, tuple(notes))
    else:
        e = est
        t_log = e.t
        cols = [_col(e, k) for k in ("x", "y", "z", "roll", "pitch", "yaw")]
        if ref is not None and _col(ref, "t_scenario") is not None and len(ref.t) == len(e.t):
            cols += [_col(ref, k) for k in ("t_scenario", "x", "y", "z", "yaw")]
        else:
            cols += [np.full(len(t_log), np.nan)] * 5
            notes.append("offboard_reference: missing or of another length; no position setpoint")
        if tgt is not None and len(tgt.t) == len(e.t):
            cols += [_col(tgt, k) for k in ("roll_d", "pitch_d", "yaw_d")]
        else:
            cols += [np.full(len(t_log), np.nan)] * 3
            notes.append("offboard_attitude_target: missing or of another length; no attitude setpoint")
        t_log, x, y, z, r, p, w, ts, sx, sy, sz, sw, rd, pd, wd = _sorted(t_log, *cols)
        if not np.isfinite(ts).all():
            ts = t_log - (t_log[0] if len(t_log) else 0.0)
        source = "offboard_estimate/offboard_reference (float32)"
    if len(ts) > 1 and np.any(np.diff(ts) < 0):
        # the logged scenario time went backwards (a corrupted sample): the metrics need one clock,
        # so order the rows by it; each bad row is one misplaced sample, not a traceback
        n_back = int(np.sum(np.diff(ts) < 0))
        ts, t_log, x, y, z, r, p, w, sx, sy, sz, sw, rd, pd, wd = _sorted(
            ts, t_log, x, y, z, r, p, w, sx, sy, sz, sw, rd, pd, wd)
        notes.append(f"scenario time not monotonic ({n_back} steps back): rows re-ordered by it")
    offset = float(ts[0] - t_log[0]) if len(ts) else 0.0
    pos = np.column_stack([x, y, z])
    att = np.column_stack([r, p, w])
    psp = np.column_stack([sx, sy, sz, sw])
    asp = np.column_stack([rd, pd, wd])
    has_psp = bool(np.isfinite(psp).any())
    has_asp = bool(np.isfinite(asp).any())
    ev = tuple((t + offset, text) for t, text in events)
    dur = float(ts[-1]) if len(ts) else 0.0
    armed, modes = None, ()
    start = float(ts[0]) if len(ts) else 0.0
    st_t, st_a = _sorted(flight.status.t, flight.status.armed) if flight.status is not None else ((), ())
    if len(st_t):
        # the autopilot's state as the node heard it (HEARTBEAT), on the node's log clock
        t_end = max(dur, float(st_t[-1]) + offset)
        armed = armed_intervals(st_t + offset, st_a.astype(bool), t_end)
        modes = mode_intervals(tuple((c.t + offset, c.name) for c in flight.mode_changes), t_end)
        start = min(start, float(st_t[0]) + offset)  # the log begins before the first control step
        notes.append(f"offboard node log: read from {source}; vehicle_status as the node heard it (HEARTBEAT)")
    else:
        notes.append(f"offboard node log: read from {source}; no vehicle_status (scored over the node's control "
                     "steps)")
    return FlightSeries(name, "node", "s since the node's first control step (scenario time)", offset, ts, pos, w,
                        ts, att, ts if has_psp else None, psp if has_psp else None, ts if has_asp else None,
                        asp if has_asp else None, armed, modes, ev, dur, start,
                        dict(flight.info), flight.partial, tuple(notes))


# --------------------------------------------------------------------------- scoring


def _wrap_deg(a):
    return (np.asarray(a, dtype=float) + 180.0) % 360.0 - 180.0


def _heading_pair(angle, ref):
    """(flown, reference) [deg] of an angle [rad] and its setpoint [rad, NaN = none].

    The flown angle is unwrapped (continuous over the whole log, so a hold before
    a step can be judged across gaps in the setpoint); the setpoint is moved by
    whole turns to within 180 deg of it, so the error is the wrapped one and a
    setpoint that crosses +-180 deg is no jump.
    """
    a = np.asarray(angle, dtype=float)
    ok = np.isfinite(a)
    flown = np.full(a.shape, np.nan)
    if ok.any():
        flown[ok] = np.degrees(np.unwrap(a[ok]))
    r = np.degrees(np.asarray(ref, dtype=float))
    return flown, flown + _wrap_deg(r - flown)


def _json(v):
    return metrics.json_value(v) if isinstance(v, (float, int, np.floating, np.integer)) and not isinstance(
        v, bool) else v


def _integrals(pieces):
    """Sum of the error integrals over pieces ``[(t, e), ...]`` (each integrated over its own span)."""
    tot = {"iae": 0.0, "itae": 0.0, "ise": 0.0, "itse": 0.0}
    got = False
    for t, e in pieces:
        if len(t) < 2:
            continue
        ok = np.isfinite(e)
        if ok.sum() < 2:
            continue
        ints = metrics.error_integrals(t[ok], e[ok], float(t[ok][0]), float(t[ok][-1]))
        if all(math.isfinite(v) for v in (ints.iae, ints.itae, ints.ise, ints.itse)):
            got = True
            for k in tot:
                tot[k] += getattr(ints, k)
    return tot if got else {k: None for k in tot}


def _tracking(pieces) -> dict | None:
    if not pieces:
        return None
    e = np.concatenate([p[1] for p in pieces])
    st = metrics.tracking_stats(e)
    if st["n"] == 0:
        return None
    out = {f"err_{k}": v for k, v in st.items() if k != "n"}
    out.update(_integrals(pieces))
    out["samples"] = st["n"]
    return {k: _json(v) for k, v in out.items()}


def _scored_intervals(s: FlightSeries, opts: ScoreOptions) -> tuple[Interval, ...]:
    lo = -math.inf if opts.t_from is None else float(opts.t_from)
    hi = math.inf if opts.t_to is None else float(opts.t_to)
    base = s.armed if s.armed is not None else (Interval(s.start, s.duration, "logged"),)
    return intersect(base, lo, hi)


def _max_age(t_src, opts: ScoreOptions) -> float:
    dt = np.diff(np.asarray(t_src, dtype=float))
    med = float(np.median(dt)) if dt.size else 0.0
    return max(float(opts.setpoint_max_age_s), 10.0 * med)


def _breaks(s: FlightSeries) -> np.ndarray:
    """Where reference pieces end: mode changes, arming and disarming."""
    b = [iv.t0 for iv in s.modes[1:]]
    for iv in s.armed or ():
        b += [iv.t0, iv.t1]
    return np.unique(np.asarray(b, dtype=float))


def _in_intervals(t, intervals) -> np.ndarray:
    m = np.zeros(len(t), dtype=bool)
    for iv in intervals:
        m |= (t >= iv.t0) & (t <= iv.t1)
    return m


def _score_channel(axes, steps_out, tracking, base, src, t, flown, ref, threshold, opts, counters, intervals,
                   breaks):
    """Segment one reference over the whole log, cut at ``breaks``; score what lies inside ``intervals``.

    The whole log is segmented (not only the scored intervals) so that a step at
    the start of a scored interval can look back at where the vehicle was
    holding. A step is scored when it starts inside the intervals (over its
    piece's samples there); every other scored sample is tracking.
    """
    ref = np.where(np.isfinite(flown), ref, np.nan)
    seg = segment_reference(t, ref, threshold, min_hold_s=opts.min_hold_s, breaks=breaks, flown=flown)
    steps = {st.t: st for st in seg.steps}
    scored = _in_intervals(t, intervals)
    prev = None
    for piece in seg.pieces:
        idx = np.arange(piece.i0, piece.i1)[scored[piece.i0:piece.i1]]
        if piece.kind == "step" and scored[piece.i0] and len(idx) > 1:
            step = steps[piece.t0]
            n = counters.get(base, 0) + 1
            counters[base] = n
            key = base if n == 1 else f"{base}{n}"
            i1 = int(idx[-1]) + 1
            if step.from_estimate:
                sl = slice(piece.i0, i1)
                m = metrics.axis_metrics(t[sl], flown[sl], ref[sl], step.t, y_initial=step.before)
            else:  # the piece before it is in the same run (no gap or break between them)
                lo = prev.i0 if prev is not None and prev.i1 == piece.i0 else piece.i0 - 1
                lo = max(lo, int(np.argmax(scored[lo:piece.i0 + 1])) + lo)  # not from before the window
                sl = slice(lo, i1)
                m = metrics.axis_metrics(t[sl], flown[sl], ref[sl], step.t,
                                         y_initial=None if lo < piece.i0 else step.before)
            axes[key] = {k: _json(v) for k, v in m.items()}
            steps_out.append({"axis": key, "source": src, "t_s": step.t, "from": step.before, "to": step.after,
                              "hold_until_s": step.t_end,
                              "from_estimate": step.from_estimate})
        elif len(idx):
            tracking.setdefault(base, []).append((t[idx], flown[idx] - ref[idx]))
        prev = piece


def score_log(s: FlightSeries, opts: ScoreOptions = ScoreOptions(), *, controller: str | None = None) -> dict:
    """Segment and score one log (see the module docstring for the axes).

    Parameters
    ----------
    s : FlightSeries
    opts : ScoreOptions
    controller : str, optional
        Name to report; default the log's ``controller`` info, else ``px4``.

    Returns
    -------
    dict
        The ``px4-smc simulate --json`` schema; ``extras`` holds what was found
        (armed intervals, modes, steps, the scored window) and ``not_scored``.
    """
    with np.errstate(all="ignore"):  # a damaged log's huge samples may overflow: they score as None
        return _score_log(s, opts, controller)


def _score_log(s: FlightSeries, opts: ScoreOptions, controller: str | None) -> dict:
    intervals = _scored_intervals(s, opts)
    axes: dict[str, Any] = {}
    steps: list[dict] = []
    not_scored: list[str] = []
    tracking: dict[str, list] = {}
    counters: dict[str, int] = {}
    pos_thr = float(opts.position_threshold)
    ang_thr = float(opts.angle_threshold_deg)
    breaks = _breaks(s)

    # position setpoint: steps and continuous references
    if s.psp is None:
        not_scored.append("position steps and tracking: no position setpoint in the log")
    elif s.pos is None:
        not_scored.append("position steps and tracking: no local position in the log")
    else:
        ref_all = zoh(s.psp_t, s.psp, s.pos_t, _max_age(s.psp_t, opts))
        t = s.pos_t
        for i, ax in enumerate(_POS_AXES):
            ref = ref_all[:, i]
            if ax == "yaw":
                flown, ref = _heading_pair(s.yaw, ref)
                thr = ang_thr
            else:
                flown = s.pos[:, i]
                thr = pos_thr
            _score_channel(axes, steps, tracking, ax, "position setpoint", t, flown, ref, thr, opts, counters,
                           intervals, breaks)
        if not any(k in counters for k in _POS_AXES):
            not_scored.append("position step metrics: no step found in the position setpoint")
    for ax in _POS_AXES:
        tr = _tracking(tracking.get(ax, []))
        if tr is not None:
            axes[f"{ax}~"] = tr

    # attitude setpoint: tracking, and steps found in it
    if s.asp is None:
        not_scored.append("attitude-setpoint tracking: no attitude setpoint in the log")
    elif s.att is None:
        not_scored.append("attitude-setpoint tracking: no attitude in the log")
    else:
        sp_all = zoh(s.asp_t, s.asp, s.att_t, _max_age(s.asp_t, opts))
        att_track: dict[str, list] = {}
        t_all = s.att_t
        for i, (trk, stp) in enumerate(_ATT_AXES):
            flown_i, ref_i = _heading_pair(s.att[:, i], sp_all[:, i])
            for iv in intervals:
                sel = (t_all >= iv.t0) & (t_all <= iv.t1)
                ok = sel & np.isfinite(ref_i) & np.isfinite(flown_i)
                att_track.setdefault(trk, []).append((t_all[ok], (flown_i - ref_i)[ok]))
            _score_channel(axes, steps, {}, stp, "attitude setpoint", t_all, flown_i, ref_i, ang_thr, opts,
                           counters, intervals, breaks)
        for trk, _ in _ATT_AXES:
            tr = _tracking(att_track.get(trk, []))
            if tr is not None:
                axes[trk] = tr
        if not any(k in axes for k, _ in _ATT_AXES):
            not_scored.append("attitude-setpoint tracking: no attitude sample inside the scored window")
    if not intervals:
        not_scored.append("everything: the scored window is empty (no armed or logged time inside --from/--to)")

    ex: dict[str, Any] = {
        "diverged": False,
        "duration_s": _json(s.duration),
        "log": s.name + ".ulg",
        "log_source": s.source,
        "partial": bool(s.partial),
        "time_base": s.time_base,
    }
    for k in ("sys_name", "ver_hw", "ver_sw_branch", "scenario", "vehicle_profile"):
        if k in s.info:
            ex[k] = str(s.info[k])
    rel = s.info.get("ver_sw_release")
    if isinstance(rel, (int, np.integer)) and rel > 0:
        rel = int(rel)
        ex["px4_release"] = f"v{(rel >> 24) & 0xFF}.{(rel >> 16) & 0xFF}.{(rel >> 8) & 0xFF}"
    ex["armed"] = None if s.armed is None else [[iv.t0, iv.t1] for iv in s.armed]
    ex["armed_at_start"] = None if not s.armed else bool(s.armed[0].t0 <= s.start)
    ex["modes"] = [[iv.t0, iv.t1, iv.label] for iv in s.modes]
    ex["scored_window"] = [[iv.t0, iv.t1] for iv in intervals]
    ex["steps"] = steps
    ex["setpoints"] = {"position": 0 if s.psp_t is None else int(len(s.psp_t)),
                       "attitude": 0 if s.asp_t is None else int(len(s.asp_t))}
    ex["events"] = [[t, text] for t, text in s.events]
    ex["not_scored"] = not_scored
    ex["notes"] = list(s.notes)
    name = controller or str(s.info.get("controller") or ("px4" if s.info.get("sys_name") == "PX4" else "unknown"))
    return {"scenario": s.name, "controller": name, "seed": None, "axes": axes, "extras": ex}


# --------------------------------------------------------------------------- presentation


def _t(v):
    return "?" if v is None else f"{v:.2f}"


def found_lines(scored: dict) -> list[str]:
    """What was found in a log, as the lines ``px4-smc replay`` prints above the table."""
    ex = scored["extras"]
    head = f"log {ex['log']}: {ex.get('sys_name', '?')}"
    if "px4_release" in ex:
        head += f" {ex['px4_release']}"
    if "ver_sw_branch" in ex:
        head += f" ({ex['ver_sw_branch']})"
    if "ver_hw" in ex:
        head += f" on {ex['ver_hw']}"
    head += f", {ex['duration_s']:.2f} s" if ex.get("duration_s") is not None else ""
    lines = [head + (" [PARTIAL: file damaged, what could be read]" if ex["partial"] else "")]
    lines.append(f"  time base: {ex['time_base']}")
    if ex["armed"] is None:
        lines.append("  armed: not logged (no vehicle_status)")
    elif not ex["armed"]:
        lines.append("  armed: never")
    else:
        lines.append("  armed: " + ", ".join(f"{_t(a)} .. {_t(b)} s" for a, b in ex["armed"])
                     + (" (already armed when the log starts)" if ex.get("armed_at_start") else ""))
    if ex["modes"]:
        lines.append("  modes: " + ", ".join(f"{m} {_t(a)} .. {_t(b)} s" for a, b, m in ex["modes"]))
    else:
        lines.append("  modes: not logged")
    sp = ex["setpoints"]
    lines.append(f"  setpoints: position {sp['position']} samples, attitude {sp['attitude']} samples")
    if ex["steps"]:
        lines.append("  steps: " + ", ".join(f"{s['axis']} at {_t(s['t_s'])} s ({s['from']:.4g} -> {s['to']:.4g})"
                                             for s in ex["steps"]))
    else:
        lines.append("  steps: none found")
    lines.append("  scored: " + (", ".join(scored["axes"]) or "nothing"))
    for n in ex["not_scored"]:
        lines.append(f"  not scored: {n}")
    for n in ex["notes"]:
        lines.append(f"  note: {n}")
    for t, text in ex["events"][:12]:
        lines.append(f"  event {_t(t)} s: {text}")
    if len(ex["events"]) > 12:
        lines.append(f"  ... {len(ex['events']) - 12} more events (see --json)")
    return lines


def table_view(scored: dict) -> dict:
    """The scored dict with only scalar extras (what :func:`format_table` prints)."""
    ex = {k: v for k, v in scored["extras"].items()
          if not isinstance(v, (list, dict)) and k not in ("armed", "armed_at_start")}
    return {**scored, "extras": ex}


def compare_scored(results: list[dict]) -> dict:
    """Ratios of every metric to the first log's, axis by axis.

    Returns
    -------
    dict
        ``{"logs": results, "ratios": [{"log": name, "axes": {axis: {metric: ratio}}}, ...]}``
        for the second log on; a ratio is None where either value is missing
        or the first is zero.
    """
    base = results[0]["axes"] if results else {}
    ratios = []
    for r in results[1:]:
        axes = {}
        for ax, m in r["axes"].items():
            b = base.get(ax)
            if b is None:
                continue
            row = {}
            for k, v in m.items():
                bv = b.get(k)
                if isinstance(v, bool) or isinstance(bv, bool) or k.startswith("window") or k == "samples":
                    continue
                if isinstance(v, (int, float)) and isinstance(bv, (int, float)) and bv != 0:
                    row[k] = metrics.json_value(v / bv)
                elif k in b:
                    row[k] = None
            axes[ax] = row
        ratios.append({"log": r["extras"].get("log", r["scenario"]), "axes": axes})
    return {"logs": results, "ratios": ratios}


def json_safe(obj: Any) -> Any:
    """A copy of nested dicts/lists with every non-finite float replaced by None (strict JSON).

    A damaged log can hold huge or non-finite samples whose statistics overflow.
    """
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return metrics.json_value(obj)
    return obj

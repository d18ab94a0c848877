"""Re-run the control law on a recorded flight: what it would have commanded vs what was commanded.

``px4-smc replay LOG --rerun`` feeds the logged state estimates and setpoints
through the node's own step (:func:`px4_smc.offboard.laws.control_step`: the
position law with its observers, the thrust model and the supervisor) at the
logged timestamps, starting from the law's initial state, and compares every
output channel with the logged one.

Where the inputs come from
--------------------------
* A log the offboard node wrote (``px4-smc fly --out``) has ``offboard_law_io``:
  control_step's inputs exactly as the node passed them (vehicle time t, dt,
  the estimate, the full setpoint with its feed-forward) and what it sent, all
  as IEEE double, and the info ``replay_setup`` (JSON: the law's dataclass, the
  vehicle profile after the hover-thrust parameter was read, the thrust model's
  full thrust, gravity, the safety limits). Re-run with those, the outputs are
  identical bit for bit: the law is a pure function of these doubles, and
  Python's float repr in the JSON round-trips every gain exactly.
  (The float32 ``offboard_*`` topics could not give this: Euler angles from the
  quaternion and the scenario's reference are doubles that float32 rounds.)
* Any other log (PX4, the fake vehicle): ``vehicle_local_position`` samples are
  the steps; attitude, body rates (``sensor_combined``, else 0) and the position
  setpoint are held (zero-order) at those times, NaN velocity setpoints read as 0,
  dt is the sample spacing clipped to 0.1 s; the logged command is
  ``vehicle_attitude_setpoint`` (roll, pitch, yaw, thrust). A PX4 log was not
  flown by this law: the difference is a comparison, not a regression.

Pure functions and frozen dataclasses; the only I/O is in the caller and :func:`plot_rerun`'s PNG.
It lives with the node (it runs the node's step) and reads the log through :mod:`px4_smc.logs`.
"""

from __future__ import annotations

import importlib
import json
import math
import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import metrics
from ..config import ConfigError, build
from ..control.base import Setpoint
from ..estimate import StateEstimate
from ..logs.node_log import CTL_KEYS, IO_EST_KEYS, IO_SP_KEYS, topic_name
from ..logs.reader import Flight
from ..logs.segments import zoh
from ..plots import _plt, save_figure
from .laws import build_position_law, control_step
from .profile import VehicleProfile
from .supervisor import FLAG_ON_GROUND, SafetyLimits

__all__ = [
    "RerunError",
    "RerunInputs",
    "RerunSetup",
    "ChannelDiff",
    "RerunResult",
    "rerun_inputs",
    "setup_from_log",
    "setup_for_gains",
    "rerun",
    "rerun_report",
    "format_rerun",
    "plot_rerun",
]

#: Node log channels compared (name, unit).
NODE_CHANNELS = (("roll_d", "rad"), ("pitch_d", "rad"), ("yaw_d", "rad"), ("thrust", "-"),
                 ("tau_thrust", "-"), ("thrust_raw", "-"), ("q_d[0]", "-"), ("q_d[1]", "-"), ("q_d[2]", "-"),
                 ("q_d[3]", "-"))
#: The law's logged signals compared at float32 (offboard_controller): surfaces and force observers.
OBSERVER_KEYS = CTL_KEYS
#: PX4 log channels compared (vehicle_attitude_setpoint).
PX4_CHANNELS = (("roll_d", "rad"), ("pitch_d", "rad"), ("yaw_d", "rad"), ("thrust", "-"))



class RerunError(ValueError):
    """The log cannot be re-run (one line: what is missing)."""


@dataclass(frozen=True, eq=False)
class RerunInputs:
    """What the law is fed, step by step.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Vehicle time of each step [s] (the estimate's time of validity).
    t_base : ndarray, shape (N,)
        The same steps on the replay's time base [s] (scenario time for the
        node's logs, s since the log start otherwise; as ``px4-smc replay`` scores).
    dt : ndarray, shape (N,)
        dt handed to the law [s].
    est : ndarray, shape (N, 12)
        x, y, z [m], vx, vy, vz [m/s], roll, pitch, yaw [rad], p, q, r [rad/s].
    sp : ndarray, shape (N, 12)
        Setpoint position [m], velocity [m/s], acceleration [m/s^2], yaw [rad],
        yaw rate [rad/s], yaw acceleration [rad/s^2].
    logged : ndarray, shape (N, k)
        The commanded channels as logged.
    channels : tuple of (str, str)
        Channel names and units of ``logged``.
    source : str
        Where the inputs came from.
    exact : bool
        True when the inputs are the node's own doubles (a bit-exact re-run is expected).
    observers : ndarray, shape (N, 6), or None
        The node's logged law signals ``s_x, s_y, s_z`` (sliding surfaces) and
        ``d_x, d_y, d_z`` (force observers, m/s^2), ``offboard_controller``
        (float32 in the log); None for other logs.
    on_ground : ndarray of bool, shape (N,), or None
        The steps the node ran in its ground phase (``FLAG_ON_GROUND`` in the logged
        ``supervisor_flags``): the law is re-run from its initial state there, as the node did.
    """

    t: np.ndarray
    t_base: np.ndarray
    dt: np.ndarray
    est: np.ndarray
    sp: np.ndarray
    logged: np.ndarray
    channels: tuple[tuple[str, str], ...]
    source: str
    exact: bool
    observers: np.ndarray | None = None
    on_ground: np.ndarray | None = None


@dataclass(frozen=True)
class RerunSetup:
    """The law and the step's parameters.

    Attributes
    ----------
    controller : str
    law : object
        A :class:`~px4_smc.control.base.PositionLaw`.
    profile : VehicleProfile
    full_thrust : float
        N at normalised thrust 1.
    gravity : float
        m/s^2.
    limits : SafetyLimits
    gains_source : str
        ``log`` (the logged law) or the gain file's path.
    """

    controller: str
    law: Any
    profile: Any
    full_thrust: float
    gravity: float
    limits: Any
    gains_source: str


@dataclass(frozen=True)
class ChannelDiff:
    """Rerun minus logged on one channel.

    Attributes
    ----------
    name, unit : str
    n : int
        Steps compared (both finite, or both NaN).
    rms, max_abs : float or None
        RMS and largest |difference| [unit] over the steps where both are finite.
    t_max : float or None
        Time of the largest difference [s, replay time base]; None if all are 0.
    identical : int
        Steps whose two values are the same IEEE double (NaN equals NaN).
    """

    name: str
    unit: str
    n: int
    rms: float | None
    max_abs: float | None
    t_max: float | None
    identical: int


@dataclass(frozen=True, eq=False)
class RerunResult:
    """A re-run: the inputs, what the law commands now, the differences.

    ``observer_diffs`` compares the law's surfaces and observers (``OBSERVER_KEYS``)
    rounded to float32 with the node's float32 ``offboard_controller`` (empty for
    other logs); they are diagnostics and do not enter :attr:`bit_exact`.
    """

    inputs: RerunInputs
    rerun: np.ndarray
    diffs: tuple[ChannelDiff, ...]
    refused: int
    setup: RerunSetup
    observers: np.ndarray | None = None
    observer_diffs: tuple[ChannelDiff, ...] = ()

    @property
    def bit_exact(self) -> bool:
        """Every channel of every step is the same double as logged."""
        n = len(self.inputs.t)
        return all(d.identical == n for d in self.diffs)


# --------------------------------------------------------------------------- inputs


def _fields(ts, names):
    cols = []
    for n in names:
        v = ts.fields.get(n)
        if v is None:
            raise RerunError(f"{ts.name}: field {n} missing")
        cols.append(np.asarray(v, dtype=np.float64))
    return np.column_stack(cols) if cols else np.zeros((len(ts.t), 0))


def rerun_inputs(flight: Flight, t_from: float | None = None, t_to: float | None = None) -> RerunInputs:
    """The law's inputs and the logged commands of a flight.

    Parameters
    ----------
    flight : Flight
        Read with ``extra_topics`` including ``offboard_law_io``.
    t_from, t_to : float, optional
        Keep the steps inside [t_from, t_to] [s, on the replay's time base]. The
        law starts from its initial state at the first kept step, so a window
        that cuts the start of a node log is not expected to match bit for bit.

    Raises
    ------
    RerunError
        When the log lacks what the law needs (estimate or position setpoint).
    """
    io = flight.extra.get((topic_name("io"), 0))
    if io is not None:
        t = _fields(io, ("t",))[:, 0]
        t_base = t - t[0] if len(t) else t
        dt = _fields(io, ("dt",))[:, 0]
        est = _fields(io, IO_EST_KEYS)
        sp = _fields(io, IO_SP_KEYS)
        q = io.fields
        logged = [_fields(io, (n,))[:, 0] for n, _ in NODE_CHANNELS[:6]]
        for i in range(4):
            key = f"q_d[{i}]"
            if key not in q:
                raise RerunError(f"offboard_law_io: field {key} missing")
            logged.append(np.asarray(q[key], dtype=np.float64))
        ctl = flight.extra.get((topic_name("ctl"), 0))
        obs = None
        if ctl is not None and len(ctl.t) == len(t) and all(k in ctl.fields for k in OBSERVER_KEYS):
            obs = np.column_stack([np.asarray(ctl.fields[k], dtype=np.float64) for k in OBSERVER_KEYS])
        ground = None
        if "supervisor_flags" in q:
            ground = (np.asarray(q["supervisor_flags"]).astype(np.int64) & FLAG_ON_GROUND) != 0
        inputs = RerunInputs(t, t_base, dt, est, sp, np.column_stack(logged), NODE_CHANNELS,
                             "offboard_law_io (the node's own inputs, double)", True, obs, ground)
    else:
        if any(k[0] == topic_name("est") for k in flight.extra):
            raise RerunError("this node log has no offboard_law_io (written by an older node or in "
                             "px4-position mode): nothing to re-run exactly")
        lp, att, psp, asp = flight.local_position, flight.attitude, flight.position_setpoint, flight.attitude_setpoint
        missing = [n for n, v in (("vehicle_local_position", lp), ("vehicle_attitude", att),
                                  ("a position setpoint (vehicle_local_position_setpoint, trajectory_setpoint)",
                                   psp), ("vehicle_attitude_setpoint", asp)) if v is None]
        if missing:
            raise RerunError("cannot re-run the law: not in the log: " + "; ".join(missing))
        t_log = np.asarray(lp.t, dtype=np.float64)
        ok = np.isfinite(t_log)
        order = np.argsort(t_log[ok], kind="stable")
        idx = np.flatnonzero(ok)[order]
        t_log = t_log[idx]
        keep = t_log >= float(np.nanmin(psp.t))
        idx, t_log = idx[keep], t_log[keep]
        n = len(t_log)
        e = np.column_stack([np.asarray(getattr(lp, k), dtype=np.float64)[idx] for k in ("x", "y", "z", "vx", "vy",
                                                                                           "vz")])
        eul = zoh(att.t, np.column_stack([att.roll, att.pitch, att.yaw]), t_log)
        if flight.sensor_combined is not None:
            rates = zoh(flight.sensor_combined.t, flight.sensor_combined.gyro, t_log)
            rates = np.where(np.isfinite(rates), rates, 0.0)
        else:
            rates = np.zeros((n, 3))
        est = np.column_stack([e, eul, rates])
        s = zoh(psp.t, np.column_stack([psp.x, psp.y, psp.z, psp.vx, psp.vy, psp.vz, psp.yaw]), t_log)
        s[:, 3:6] = np.where(np.isfinite(s[:, 3:6]), s[:, 3:6], 0.0)
        yaw_sp = np.where(np.isfinite(s[:, 6]), s[:, 6], eul[:, 2])
        sp = np.column_stack([s[:, 0:6], np.zeros((n, 3)), yaw_sp, np.zeros((n, 2))])
        a = zoh(asp.t, np.column_stack([asp.roll, asp.pitch, asp.yaw, -asp.thrust_body[:, 2]]), t_log)
        dt = np.concatenate([[0.0], np.minimum(np.diff(t_log), 0.1)]) if n else np.zeros(0)
        t = t_log + flight.start_timestamp_us * 1e-6
        inputs = RerunInputs(t, t_log, dt, est, sp, a, PX4_CHANNELS,
                             "PX4 topics (float32, held at the vehicle_local_position samples)", False)
    lo = -math.inf if t_from is None else float(t_from)
    hi = math.inf if t_to is None else float(t_to)
    sel = (inputs.t_base >= lo) & (inputs.t_base <= hi)
    if not sel.all():
        inputs = replace(inputs, t=inputs.t[sel], t_base=inputs.t_base[sel], dt=inputs.dt[sel], est=inputs.est[sel],
                         sp=inputs.sp[sel], logged=inputs.logged[sel],
                         observers=None if inputs.observers is None else inputs.observers[sel],
                         on_ground=None if inputs.on_ground is None else inputs.on_ground[sel])
    if len(inputs.t) == 0:
        raise RerunError("no control step to re-run in the log (or in --from/--to)")
    return inputs


# --------------------------------------------------------------------------- setup


def _law_class(path: str):
    mod, _, name = str(path).rpartition(".")
    if not mod.startswith("px4_smc.control"):
        raise RerunError(f"replay_setup: law {path!r} is not a px4_smc.control law")
    try:
        return getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError):
        raise RerunError(f"replay_setup: no law {path!r} in this version of px4_smc") from None


def setup_from_log(flight: Flight) -> RerunSetup | None:
    """The node's law and step parameters from the log's ``replay_setup`` info (None if absent).

    Raises
    ------
    RerunError
        The info is there but unreadable (corrupted log).
    ConfigError
        A logged field does not validate.
    """
    raw = flight.info.get("replay_setup")
    if raw is None:
        return None
    try:
        d = json.loads(str(raw))
        cls = _law_class(d["law"])
        src = f"{flight.path}: replay_setup"
        law = build(cls, d["law_fields"], src, "law_fields")
        profile = build(VehicleProfile, d["profile"], src, "profile")
        limits = build(SafetyLimits, d["limits"], src, "limits")
        return RerunSetup(str(d["controller"]), law, profile, float(d["full_thrust"]), float(d["gravity"]), limits,
                          "log")
    except (RerunError, ConfigError):
        raise
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise RerunError(f"replay_setup info unreadable ({type(exc).__name__}: {exc})") from None


def setup_for_gains(controller: str, loaded_gains, cfg, profile, *, limits=None, full_thrust: float | None = None,
                    gravity: float | None = None, allow_unstable: bool = False) -> RerunSetup:
    """A setup with the law built from a gain file, as ``px4-smc fly`` builds it.

    Parameters
    ----------
    controller : {"smc", "pid-position", "pid-rate"}
    loaded_gains : LoadedGains
    cfg : Config
    profile : VehicleProfile
    limits : SafetyLimits, optional
        Default ``SafetyLimits()``.
    full_thrust : float, optional
        N at thrust 1; default the profile's.
    gravity : float, optional
        m/s^2; default ``cfg.home.gravity``.
    """
    g = cfg.home.gravity if gravity is None else float(gravity)
    if gravity is not None:
        cfg = replace(cfg, home=replace(cfg.home, gravity=g))
    law = build_position_law(controller, loaded_gains, cfg, profile, allow_unstable=allow_unstable)
    ft = profile.full_thrust(g) if full_thrust is None else float(full_thrust)
    src = str(loaded_gains.path) + (f" ({loaded_gains.source})" if loaded_gains.source else "")
    return RerunSetup(controller, law, profile, ft, g, limits or SafetyLimits(), src)


# --------------------------------------------------------------------------- the re-run


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Elementwise: the same double (bit pattern, with every NaN equal to every NaN)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    return (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))


def rerun(inputs: RerunInputs, setup: RerunSetup) -> RerunResult:
    """Run the law over every logged step and compare with what was commanded.

    Parameters
    ----------
    inputs : RerunInputs
    setup : RerunSetup

    Returns
    -------
    RerunResult
        ``rerun`` has the channels of ``inputs.channels``; the node's refusals
        (non-finite input, the first step's dt = 0) are reproduced too.
    """
    law, vehicle = setup.law, setup.profile.vehicle
    state = law.initial_state()
    n = len(inputs.t)
    out = np.full((n, len(inputs.channels)), np.nan)
    refused = 0
    node = len(inputs.channels) == len(NODE_CHANNELS)
    obs = np.full((n, len(OBSERVER_KEYS)), np.nan)
    for i in range(n):
        if i > 0 and inputs.dt[i] == 0.0:  # the node re-started the law (telemetry back after a fall-back)
            state = law.initial_state()
        e, s = inputs.est[i], inputs.sp[i]
        est = StateEstimate(t=float(inputs.t[i]), position=np.array(e[0:3]), velocity=np.array(e[3:6]),
                            euler=np.array(e[6:9]), rates=np.array(e[9:12]))
        sp = Setpoint(position=(float(s[0]), float(s[1]), float(s[2])), velocity=(float(s[3]), float(s[4]),
                      float(s[5])), acceleration=(float(s[6]), float(s[7]), float(s[8])), yaw=float(s[9]),
                      yaw_rate=float(s[10]), yaw_accel=float(s[11]))
        ground = bool(inputs.on_ground[i]) if inputs.on_ground is not None else False
        res = control_step(law, state, est, sp, float(inputs.dt[i]), vehicle=vehicle,
                           full_thrust=setup.full_thrust, limits=setup.limits, on_ground=ground)
        state = res.state
        if "refused" in res.outputs:
            refused += 1
        att = res.attitude
        row = [*att.euler, att.thrust]
        if node:
            row += [res.tau_thrust, res.thrust_raw, *att.q]
        out[i] = row
        obs[i] = [float(res.outputs.get(k, math.nan)) for k in OBSERVER_KEYS]
    odiffs: tuple[ChannelDiff, ...] = ()
    if inputs.observers is not None:
        with np.errstate(over="ignore", invalid="ignore"):
            obs32 = obs.astype(np.float32).astype(np.float64)  # the node logs them as float32
        odiffs = _diffs(replace(inputs, logged=inputs.observers,
                                channels=tuple((k, "m/s^2" if k[0] == "d" else "-") for k in OBSERVER_KEYS)), obs32)
    return RerunResult(inputs, out, _diffs(inputs, out), refused, setup, obs, odiffs)


def _diffs(inputs: RerunInputs, out: np.ndarray) -> tuple[ChannelDiff, ...]:
    res = []
    for j, (name, unit) in enumerate(inputs.channels):
        a, b = out[:, j], inputs.logged[:, j]
        same = _same(a, b)
        fin = np.isfinite(a) & np.isfinite(b)
        with np.errstate(invalid="ignore"):
            d = np.where(fin, a - b, np.nan)
            if name in ("roll_d", "pitch_d", "yaw_d"):
                d = np.where(same, 0.0, (d + math.pi) % (2.0 * math.pi) - math.pi)
        both_nan = np.isnan(a) & np.isnan(b)
        if fin.any():
            k = int(np.nanargmax(np.where(fin, np.abs(d), -1.0)))
            with np.errstate(over="ignore", invalid="ignore"):
                rms, mx = float(np.sqrt(np.mean(d[fin] ** 2))), float(abs(d[k]))
            tmax = float(inputs.t_base[k]) if mx > 0 else None
        else:
            rms = mx = tmax = None
        res.append(ChannelDiff(name, unit, int(fin.sum() + both_nan.sum()), rms, mx, tmax, int(same.sum())))
    return tuple(res)


def rerun_report(result: RerunResult) -> dict:
    """A re-run as JSON-ready data (the ``rerun`` block of ``px4-smc replay --rerun --json``)."""
    inp = result.inputs
    n = len(inp.t)

    chans = {d.name: {"unit": d.unit, "rms": metrics.json_value(d.rms), "max_abs": metrics.json_value(d.max_abs),
                      "t_max_s": metrics.json_value(d.t_max),
                      "identical_steps": d.identical, "compared_steps": d.n} for d in result.diffs}
    return {
        "steps": n,
        "inputs": inp.source,
        "controller": result.setup.controller,
        "gains": result.setup.gains_source,
        "vehicle_profile": getattr(result.setup.profile, "name", ""),
        "bit_exact": result.bit_exact,
        "refused_steps": result.refused,
        "t_first_s": float(inp.t_base[0]) if n else None,
        "t_last_s": float(inp.t_base[-1]) if n else None,
        "channels": chans,
        "observers_float32": {d.name: {"unit": d.unit, "rms": metrics.json_value(d.rms),
                                       "max_abs": metrics.json_value(d.max_abs),
                                       "identical_steps": d.identical} for d in result.observer_diffs},
    }


def format_rerun(report: dict) -> str:
    """The plain-text rerun table: RMS and max |difference| per channel."""
    lines = [f"rerun: {report['controller']} ({report['gains']}) on {report['steps']} steps, inputs from "
             f"{report['inputs']}; {report['refused_steps']} step(s) refused by the law",
             "  " + "channel".ljust(12) + "unit".ljust(6) + "rms".ljust(14) + "max_abs".ljust(14)
             + "t_max_s".ljust(12) + "identical"]
    for name, c in report["channels"].items():
        def f(v):
            return "-" if v is None else f"{v:.4g}"
        lines.append("  " + name.ljust(12) + c["unit"].ljust(6) + f(c["rms"]).ljust(14) + f(c["max_abs"]).ljust(14)
                     + f(c["t_max_s"]).ljust(12) + f"{c['identical_steps']}/{report['steps']}")
    obs = report.get("observers_float32") or {}
    if obs:
        same = all(c["identical_steps"] == report["steps"] for c in obs.values())
        worst = max((c["max_abs"] or 0.0) for c in obs.values())
        lines.append("  surfaces and observers (s_x..s_z, d_x..d_z, as logged in float32): "
                     + ("identical" if same else f"differ, max |diff| {worst:.4g}"))
    lines.append("  bit for bit identical to the log" if report["bit_exact"]
                 else "  differs from the log (see max_abs)")
    return "\n".join(lines)


def plot_rerun(result: RerunResult, path: str | os.PathLike[str]) -> None:
    """Logged vs re-run command per channel (roll, pitch, yaw in deg; thrust) and their difference.

    Parameters
    ----------
    result : RerunResult
    path : path-like
        PNG to write.
    """
    plt = _plt()
    inp = result.inputs
    chans = [c for c in inp.channels if c[0] in ("roll_d", "pitch_d", "yaw_d", "thrust")]
    fig, axs = plt.subplots(len(chans), 2, figsize=(11, 2.4 * len(chans)), sharex=True, squeeze=False)
    names = [c[0] for c in inp.channels]
    t = inp.t_base
    for row, (name, unit) in enumerate(chans):
        j = names.index(name)
        a, b = result.rerun[:, j], inp.logged[:, j]
        scale, u = (np.degrees(1.0), "deg") if unit == "rad" else (1.0, unit)
        axs[row, 0].plot(t, scale * b, "k--", lw=1, label="logged")
        axs[row, 0].plot(t, scale * a, lw=1, label="re-run")
        axs[row, 0].set_ylabel(f"{name} ({u})")
        d = a - b
        if unit == "rad":
            d = (d + np.pi) % (2 * np.pi) - np.pi
        axs[row, 1].plot(t, scale * d, lw=1)
        axs[row, 1].set_ylabel(f"re-run - logged ({u})")
    axs[0, 0].legend(loc="best", fontsize=8)
    for ax in axs[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(f"re-run of {result.setup.controller} ({result.setup.gains_source}): "
                 + ("bit for bit identical" if result.bit_exact else "differs"))
    fig.tight_layout()
    save_figure(fig, path)

"""``px4-smc simulate``: fly a scenario in-process and print its metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..gains import CONTROLLERS, make_controller
from ..scenarios import list_scenarios, load_scenario
from ..scoring import format_table, score_flight
from ..simulate import SimResult, simulate
from .common import UserError, add_config_args, config_from_args, number, resolve_gains

__all__ = ["register", "run_one", "write_outputs"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="fly a scenario in-process and print its metrics",
        description="Fly one of the paper's scenarios on the in-process model and print "
        "Mp, Ts, Tr, IAE, ITAE, ISE, ITSE per axis. Scenarios: " + ", ".join(list_scenarios()),
    )
    p.add_argument("scenario", help="scenario name (configs/scenarios) or YAML path")
    p.add_argument("--controller", default="smc", choices=[*CONTROLLERS, "all"])
    p.add_argument("--gains", default="tuned",
                   help="tuned | paper | robust | FILE (default tuned: the PSO-tuned sets; paper = Tables 7-9; robust: "
                   "tuned on sampled plants against the robustness targets, SMC and ASMC; "
                   "see README, Gains)")
    p.add_argument("--estimator", choices=["truth", "ekf"], help="override simulation.estimator")
    p.add_argument("--seed", type=number(int, ge=0), help="noise seed (default simulation.seed)")
    p.add_argument("--duration", type=number(gt=0, le=3600), help="override the scenario's duration (s, at most 3600)")
    p.add_argument("--inner", choices=["smc", "px4"],
                   help="inner (attitude) loop: the controller's own (default), smc (eq. 19-36 with the paper's "
                        "gains, or the SMC file's own for --controller smc) or px4 (PX4's attitude P + rate PID "
                        "with PX4's defaults, as the fake vehicle's --inner px4)")
    p.add_argument("--outer-rate", type=number(gt=0), metavar="HZ",
                   help="step the outer (position) law at HZ and hold its output between, as the offboard "
                        "node does at its telemetry rate (px4-smc fly: 100); default: every control step")
    p.add_argument("--outer-delay", type=number(ge=0, le=1), metavar="S",
                   help="the outer (position) law sees the vehicle this round trip late (s, rounded to control "
                        "steps), as over a MAVLink link; default 0, the paper's in-process loop")
    p.add_argument("--airframe", metavar="NAME|FILE",
                   help="fly a PX4 SITL airframe as fly --airframe does (jmavsim_iris | sih_quadx | an airframe "
                        "YAML): its vehicle as the plant, PX4's inner loop with its logged parameters, PX4's "
                        "allocation, rotor lag and drag; the outer law built for the node's profile of the "
                        "airframe, its thrust through the node's thrust model, at --outer-rate (default 100 Hz, "
                        "fly's telemetry rate). Implies --inner px4")
    p.add_argument("--allow-unstable-gains", action="store_true",
                   help="fly SMC gains that break the section 2.2 stability conditions")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--out", metavar="DIR", help="write time series (CSV) and plots (PNG) here")
    add_config_args(p)
    p.set_defaults(func=_cmd)


def with_inner(ctl, inner: str | None, outer_rate: float | None, cfg, outer_delay: float | None = None):
    """``ctl`` (a CascadeController) with its inner loop replaced, its outer loop at ``outer_rate`` Hz
    and/or seeing the vehicle ``outer_delay`` s late."""
    if inner is None and outer_rate is None and not outer_delay:
        return ctl
    from ..control.base import CascadeController

    if not isinstance(ctl, CascadeController):
        raise UserError(f"--inner/--outer-rate: {getattr(ctl, 'name', ctl)!r} is not an outer + inner cascade")
    outer, law = ctl.outer, ctl.inner
    if inner == "px4":
        from ..control.px4_attitude import Px4AttitudeLaw
        from ..control.wrappers import Px4Setpoint

        law = Px4AttitudeLaw()
        # the setpoints the node sends PX4: eq. (13)'s tilt at the setpoint's yaw, the SMC's yaw law shaping
        # the yaw (its own attitude gains on the vehicle's yaw axis)
        yaw_ref = None
        if getattr(ctl, "name", "") == "smc" and hasattr(ctl.inner, "gains"):
            from ..control.yaw_reference import YawReference

            yaw_ref = YawReference(ctl.inner, cfg.vehicle, cfg.home.gravity)
        outer = Px4Setpoint(outer, yaw_ref)
    elif inner == "smc" and getattr(ctl, "name", "") != "smc":
        from ..control.smc import SmcAttitudeLaw

        law = SmcAttitudeLaw(resolve_gains("smc", "paper").gains, cfg.vehicle)
    outer = _at_rate_and_delay(outer, outer_rate, outer_delay, cfg)
    name = getattr(ctl, "name", "")
    return CascadeController(outer, law, name=name)


def _at_rate_and_delay(outer, outer_rate: float | None, outer_delay: float | None, cfg):
    """The outer law stepped at ``outer_rate`` Hz (``OuterAtRate``) and seeing the vehicle ``outer_delay``
    s late (``DelayedOuter``), as the node over a link; either may be None."""
    from ..control.wrappers import DelayedOuter, OuterAtRate

    if outer_rate is not None:
        try:
            outer = OuterAtRate(outer, outer_rate)
        except ValueError as exc:
            raise UserError(f"--outer-rate: {exc}") from None
    if outer_delay:
        outer = DelayedOuter(outer, int(round(outer_delay * cfg.simulation.control_rate)))
    return outer


def airframe_controller(controller: str, loaded, cfg, airframe, *, outer_rate: float | None = 100.0,
                        outer_delay: float | None = None, allow_unstable: bool = False,
                        yaw_feedforward: bool = True, node_setpoints: bool = True, profile=None):
    """What ``fly --airframe`` flies, as one in-process controller: (CascadeController, thrust scale).

    The outer law of ``controller`` built for the node's profile of the airframe (as the node builds
    it, :func:`px4_smc.offboard.laws.build_position_law`), at ``outer_rate`` Hz, and PX4's attitude
    + rate loop with the airframe's logged parameters; the thrust scale is the node's thrust model
    with the airframe's MPC_THR_HOVER (what the node reads from the fake vehicle). ``profile``: the
    node's vehicle profile (default :func:`~px4_smc.offboard.profile.profile_for_airframe`'s).
    """
    from ..control.base import CascadeController
    from ..control.px4_attitude import Px4AttitudeLaw, airframe_attitude_params
    from ..control.wrappers import Px4Setpoint
    from ..offboard.laws import build_position_law, build_yaw_reference
    from ..offboard.profile import profile_for_airframe, thrust_scale

    profile = profile_for_airframe(airframe) if profile is None else profile
    outer = build_position_law(controller, loaded, cfg, profile, allow_unstable=allow_unstable)
    # the setpoints the node sends PX4 (tilt at the setpoint's yaw, the SMC yaw reference); without
    # ``node_setpoints`` the law's attitude as it is (what the compiled PX4 rollout flies)
    if node_setpoints:
        outer = Px4Setpoint(outer, build_yaw_reference(controller, loaded, cfg, profile), yaw_feedforward)
    outer = _at_rate_and_delay(outer, outer_rate, outer_delay, cfg)
    hover = airframe.px4.get(profile.hover_param) if profile.hover_param else None
    ctl = CascadeController(outer, Px4AttitudeLaw(airframe_attitude_params(airframe)), name=controller)
    return ctl, thrust_scale(profile, cfg.home.gravity, hover)


def run_one(args: argparse.Namespace, cfg, sc, controller: str) -> tuple[dict, SimResult]:
    airframe = None
    which = args.gains
    if getattr(args, "airframe", None):
        from ..gains import px4_tuned_gains
        from ..model.px4_airframe import load_airframe

        if getattr(args, "inner", None) == "smc":
            raise UserError("--airframe: flies PX4's inner loop (--inner px4), not --inner smc")
        airframe = load_airframe(args.airframe)
        which = px4_tuned_gains(controller, which, airframe.name)  # as fly --airframe takes them
    loaded = resolve_gains(controller, which)
    if airframe is not None:
        rate = args.outer_rate if getattr(args, "outer_rate", None) is not None else 100.0
        ctl, scale = airframe_controller(controller, loaded, cfg, airframe, outer_rate=rate,
                                         outer_delay=getattr(args, "outer_delay", None),
                                         allow_unstable=args.allow_unstable_gains)
        res = simulate(sc, ctl, cfg, estimator=args.estimator, seed=args.seed, duration=args.duration,
                       airframe=airframe, thrust_scale=scale)
    else:
        ctl = make_controller(loaded, cfg, allow_unstable=args.allow_unstable_gains)
        ctl = with_inner(ctl, getattr(args, "inner", None), getattr(args, "outer_rate", None), cfg,
                         getattr(args, "outer_delay", None))
        res = simulate(sc, ctl, cfg, estimator=args.estimator, seed=args.seed, duration=args.duration)
    scored = score_flight(sc, res.t, res.state[:, 0:3], res.state[:, 8], res.setpoint,
                          controller=controller, seed=res.seed, observers=res.outputs,
                          force_dist=res.force_dist, torque_dist=res.torque_dist, diverged=res.diverged,
                          tilt_cmd=res.target[:, :2], tau=res.tau,
                          tilt_limit_deg=getattr(loaded.gains, "tilt_max_deg", None))
    scored["extras"]["estimator"] = res.estimator
    scored["extras"]["gains"] = loaded.source or loaded.path
    if airframe is not None:
        scored["extras"]["airframe"] = airframe.name
        scored["extras"]["inner"] = "px4"
        scored["extras"]["outer_rate_hz"] = rate
    if getattr(args, "inner", None):
        scored["extras"]["inner"] = args.inner
    if getattr(args, "outer_rate", None):
        scored["extras"]["outer_rate_hz"] = args.outer_rate
    if getattr(args, "outer_delay", None):
        scored["extras"]["outer_delay_s"] = args.outer_delay
    return scored, res


def _cmd(args: argparse.Namespace) -> int:
    cfg = config_from_args(args)
    sc = load_scenario(args.scenario)
    names = list(CONTROLLERS) if args.controller == "all" else [args.controller]
    results = []
    for name in names:
        scored, res = run_one(args, cfg, sc, name)
        results.append(scored)
        if args.out:
            write_outputs(Path(args.out), res, scored)
    if args.json:
        print(json.dumps(results[0] if len(results) == 1 else results, indent=2, allow_nan=False))
    else:
        print(format_table(results))
    return 0


def write_outputs(out: Path, res: SimResult, scored: dict) -> None:
    """Write ``<scenario>_<controller>.csv``, ``.json`` and ``.png`` into ``out`` (atomically)."""
    from ..io_util import atomic_write_text
    from ..plots import plot_flight

    out.mkdir(parents=True, exist_ok=True)
    stem = f"{res.scenario}_{res.controller}"
    cols = ["t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
            "est_x", "est_y", "est_z", "est_vx", "est_vy", "est_vz", "est_phi", "est_theta", "est_psi",
            "est_p", "est_q", "est_r", "des_x", "des_y", "des_z", "des_psi",
            "tau_T", "tau_P", "tau_R", "tau_Y", "des_phi", "des_theta", "des_psi_cmd",
            "dist_fx", "dist_fy", "dist_fz", "dist_tp", "dist_tq", "dist_tr", "wind_n", "wind_e", "wind_d",
            *sorted(res.outputs)]
    import numpy as np

    data = np.column_stack([res.t, res.state, res.estimate, res.setpoint, res.tau, res.target,
                            res.force_dist, res.torque_dist, res.wind,
                            *[res.outputs[k] for k in sorted(res.outputs)]])
    lines = [",".join(cols)] + [",".join(f"{v:.9g}" for v in row) for row in data]
    atomic_write_text(out / f"{stem}.csv", "\n".join(lines) + "\n")
    atomic_write_text(out / f"{stem}.json", json.dumps(scored, indent=2, allow_nan=False) + "\n")
    plot_flight(res, out / f"{stem}.png")

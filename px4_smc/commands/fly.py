"""``px4-smc fly``: fly a scenario over MAVLink with the offboard node and print its metrics.

Without ``--connect`` the bundled fake vehicle is started in the same process (an
asyncio task on a free loopback port, lockstep by default) and flown
(:func:`fly_fake_vehicle`: this command, not the library, puts node and test double
together); with ``--connect URL`` a running PX4 SITL (or any PX4) is flown
(:func:`px4_smc.offboard.flight.run_flight`). The output is the table (or, with
``--json``, the schema) of ``px4-smc simulate``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from .common import UserError, add_config_args, config_from_args, number
from ..gains import CONTROLLERS
from ..scenarios import list_scenarios, load_scenario
from ..scoring import format_table

__all__ = ["register", "start_fake_vehicle", "fly_fake_vehicle"]

#: The node's laws, and px4-position (PX4's own position loop: position setpoints).
CONTROLLER_CHOICES = (*CONTROLLERS, "px4-position")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fly", help="fly a scenario over MAVLink (fake vehicle or PX4 SITL) and print its metrics",
        description="Fly one of the paper's scenarios with the offboard node: the outer SMC (or a PID "
        "baseline) runs on the vehicle's telemetry and streams SET_ATTITUDE_TARGET. Without --connect the "
        "bundled fake vehicle is started and flown. Scenarios: " + ", ".join(list_scenarios()),
    )
    p.add_argument("--connect", metavar="URL",
                   help="fly a running vehicle, e.g. udpin://127.0.0.1:14540 (PX4 SITL's offboard port)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --connect URL that binds beyond loopback (e.g. udpin://0.0.0.0:14540)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key file (32 raw bytes or 64 hex characters; never on the command "
                        "line): sign what is sent, reject unsigned or wrongly signed telemetry")
    p.add_argument("--scenario", default="step", help="scenario name or YAML path (default step)")
    p.add_argument("--controller", default="smc", choices=CONTROLLER_CHOICES)
    p.add_argument("--gains", default="tuned",
                   help="tuned | paper | FILE (default tuned; see README, Gains). With the SMC and the "
                        "adaptive SMC, tuned is configs/gains/<controller>_px4_<airframe>.yaml (smc_px4_*, "
                        "asmc_px4_*) for a PX4 airframe (--airframe) or profile (--vehicle px4_sih_quadx, "
                        "jmavsim_iris, the --connect default px4_sih_quadx) when that file ships: tuned through "
                        "PX4's inner loop on that airframe")
    p.add_argument("--vehicle", default=None, metavar="PROFILE",
                   help="vehicle profile (configs/vehicles): paper, px4_sih_quadx, jmavsim_iris or a YAML path "
                        "(default: paper with the fake vehicle, px4_sih_quadx with --connect)")
    p.add_argument("--airframe", metavar="NAME|FILE",
                   help="the fake vehicle flies a PX4 SITL airframe: jmavsim_iris | sih_quadx (configs/px4_airframes/) "
                        "or an airframe YAML, with PX4's logged inner loop and allocation (as fake-vehicle "
                        "--airframe); without --vehicle the node takes the matching profile (jmavsim_iris, "
                        "px4_sih_quadx). Not with --connect or --inner smc")
    p.add_argument("--seed", type=number(int, ge=0), help="fake vehicle noise seed (default simulation.seed)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--lockstep", dest="lockstep", action="store_true", default=True,
                       help="fake vehicle runs as fast as the node answers (default, deterministic)")
    clock.add_argument("--realtime", dest="lockstep", action="store_false", help="fake vehicle in real time")
    p.add_argument("--inner", default=None, choices=("px4", "smc"),
                   help="fake vehicle inner loop: px4 (PX4's attitude + rate PID, default) or smc (eq. 19-36, "
                        "as px4-smc simulate flies it: the --gains file's own with --controller smc, "
                        "Table 7's otherwise)")
    p.add_argument("--estimator", choices=("truth", "ekf"),
                   help="fake vehicle estimator (overrides simulation.estimator, as for simulate)")
    p.add_argument("--duration", type=number(gt=0, le=3600), help="override the scenario's duration (s, at most 3600)")
    p.add_argument("--target", default="1/1", metavar="SYS/COMP", help="autopilot ids (0/0: first heartbeat)")
    p.add_argument("--rate", type=number(gt=0, le=1000), default=100.0, help="telemetry rate to request (Hz, default 100)")
    p.add_argument("--sched-fifo", type=number(int, ge=0, le=99), metavar="PRIO", default=0,
                   help="run the node under Linux SCHED_FIFO at PRIO (1-99; needs CAP_SYS_NICE, as chrt -f): "
                        "on a loaded machine the telemetry-to-setpoint tail is otherwise the scheduler's. "
                        "Real time only (--connect or --realtime)")
    p.add_argument("--odometry", action="store_true", help="use ODOMETRY instead of LOCAL_POSITION_NED")
    p.add_argument("--delay-compensation", choices=("off", "auto"), default=None,
                   help="auto: predict the state over the link's round trip (TIMESYNC) before the law runs. "
                        "Default: auto on a real-time link (--connect or --realtime), where the tuned SMC "
                        "loses its margin at 10-20 ms of one-way delay; off in lockstep, which has none")
    p.add_argument("--yaw", choices=("controller", "px4"), default="controller",
                   help="controller (default): the SMC's yaw law shapes the yaw setpoint on a model of the "
                        "vehicle's yaw axis and sends its rate as PX4's yaw-rate feed-forward; px4: the "
                        "scenario's yaw straight to PX4's yaw loop (the PIDs always)")
    p.add_argument("--yaw-feedforward", action=argparse.BooleanOptionalAction, default=True,
                   help="with --yaw controller, also send the yaw reference's rate as body_yaw_rate (PX4's "
                        "yaw-rate feed-forward; default on: the PX4 gain files' yaw reference is tuned with it)")
    p.add_argument("--velocity-blend", type=number(ge=0, le=10), default=None, metavar="TAU",
                   help="> 0: the law's velocity has its slow offset from the position's rate of change removed "
                        "over TAU s (EKF2's velocity and position disagree for seconds after a manoeuvre); "
                        "0: as reported. Default: the vehicle profile's velocity_blend_s (PX4 profiles: on)")
    p.add_argument("--position-correction", action=argparse.BooleanOptionalAction, default=None,
                   help="add EKF2's modelled position error back before the law (jMAVSim's GPS is later than "
                        "EKF2_GPS_DELAY). Default: with --connect, on where the vehicle profile models it "
                        "(jmavsim_iris); on the fake vehicle, off (it reports its state without that error)")
    p.add_argument("--gap-fallback", action=argparse.BooleanOptionalAction, default=True,
                   help="when the telemetry comes with long gaps (over 30 %% of the last second in gaps over "
                        "50 ms: a starved PX4), PX4's position controller flies the reference until it recovers "
                        "(default on; attitude laws only)")
    p.add_argument("--origin", choices=("takeoff", "local"), default="takeoff",
                   help="takeoff (default): the scenario relative to where the vehicle rests before take-off; "
                        "local: in the vehicle's local frame as it is")
    p.add_argument("--tilt-max", type=number(gt=0, le=80), default=50.0, help="supervisor tilt limit (deg, default 50)")
    p.add_argument("--geofence", type=number(), nargs=6, metavar=("NMIN", "EMIN", "DMIN", "NMAX", "EMAX", "DMAX"),
                   default=(-50.0, -50.0, -60.0, 50.0, 50.0, 1.0), help="NED box (m)")
    p.add_argument("--failsafe", choices=("hold", "land"), default="hold",
                   help="mode commanded when telemetry stops or the geofence is left")
    p.add_argument("--no-land", action="store_true", help="HOLD at the end instead of landing")
    p.add_argument("--allow-unstable-gains", action="store_true")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--out", metavar="DIR", help="write the node's ULog and the metrics JSON here")
    p.add_argument("--vehicle-log", metavar="DIR",
                   help="the fake vehicle writes its own PX4-style ULog here (its estimate and ground truth)")
    add_config_args(p)
    p.set_defaults(func=_cmd)


def _px4_gains(args: argparse.Namespace, profile, airframe):
    """``--gains tuned`` for a PX4 airframe or profile: the controller's ``<controller>_px4_<airframe>.yaml``
    if that ships (the SMC's, the adaptive SMC's), else None (:func:`px4_smc.gains.px4_tuned_gains`).

    The airframe the fake vehicle flies decides (``--airframe``), else the node's profile
    (``PROFILE_AIRFRAMES``: px4_sih_quadx -> sih_quadx, jmavsim_iris -> jmavsim_iris).
    """
    from ..gains import px4_tuned_gains
    from ..offboard.profile import PROFILE_AIRFRAMES

    name = airframe.name if airframe is not None else PROFILE_AIRFRAMES.get(profile.name)
    which = px4_tuned_gains(args.controller, args.gains, name)
    return Path(which) if which != args.gains else None


def _sched_fifo(prio: int, lockstep_fake: bool) -> None:
    """This process under SCHED_FIFO at ``prio`` (a UserError when refused or pointless)."""
    import os

    if lockstep_fake:
        raise UserError("--sched-fifo: the lockstep fake vehicle runs flat out in this process; a real-time "
                        "class would take a core from everything else (use it with --connect or --realtime)")
    if not 1 <= prio <= 99:
        raise UserError(f"--sched-fifo: expected a priority 1..99, got {prio}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except (AttributeError, OSError) as exc:
        raise UserError(f"--sched-fifo: the system refused SCHED_FIFO ({exc}); it needs Linux and "
                        "CAP_SYS_NICE (or run under chrt -f)") from None


def _target(text: str) -> tuple[int, int]:
    try:
        a, b = text.split("/")
        ids = (int(a), int(b))
    except ValueError:
        raise UserError(f"--target: expected SYS/COMP, e.g. 1/1, got {text!r}") from None
    if not all(0 <= v <= 255 for v in ids):
        raise UserError(f"--target: expected ids 0..255, got {text!r}")
    return ids


def signing_from_args(args: argparse.Namespace):
    """``--signing-key FILE`` -> SigningConfig (or None); a bad file is a one-line UserError."""
    if not getattr(args, "signing_key", None):
        return None
    from ..link import SigningConfig, load_signing_key

    try:
        return SigningConfig(load_signing_key(args.signing_key))
    except (OSError, ValueError) as exc:
        raise UserError(f"--signing-key: {exc}") from None


def check_bind(url: str, allow_remote: bool, what: str) -> None:
    """Refuse a URL that binds beyond loopback unless ``--allow-remote``."""
    from ..link import non_loopback_bind, parse_url

    try:
        host = non_loopback_bind(parse_url(url))
    except ValueError as exc:
        raise UserError(f"{what}: {exc}") from None
    if host is not None and not allow_remote:
        raise UserError(f"{what} {url}: binds {host}, beyond loopback; pass --allow-remote to mean it")


def delay_compensation_for(args: argparse.Namespace) -> str:
    """``--delay-compensation``, or its default: ``auto`` on a real-time link, ``off`` in lockstep."""
    if args.delay_compensation is not None:
        return args.delay_compensation
    lockstep_fake = args.connect is None and args.lockstep
    return "off" if lockstep_fake else "auto"


async def start_fake_vehicle(cfg, scenario, *, seed: int, lockstep: bool, inner: str | None,
                             lockstep_period: float = 0.01, signing: Any = None,
                             smc_gains: Any = None, airframe: Any = None,
                             ekf_position_error: Any = None, log_dir: Any = None) -> tuple[Any, str]:
    """Start ``sitl.FakeVehicle`` on a free loopback UDP port (it listens, the node sends first).

    ``lockstep_period`` (s) is the vehicle's frame: one frame per telemetry period
    (100 Hz) keeps one control step per frame. ``signing`` (a SigningConfig) signs
    the vehicle's link with the node's key. ``smc_gains`` (SmcGains): the attitude
    law's gains with ``inner="smc"`` (None: Table 7's). ``airframe``: a PX4 airframe to fly
    instead of the paper's plant (name, file or Px4Airframe). ``ekf_position_error``: PX4 EKF2's
    error the vehicle puts into what it reports (an Ekf2ErrorEmulation or a PositionErrorModel; None: none).
    ``log_dir``: where the vehicle writes its own PX4-style ULog (its estimate beside its ground truth).

    Returns
    -------
    (vehicle, url)
        The running vehicle (``await vehicle.stop()`` when done) and the URL the node connects to.

    Raises
    ------
    RuntimeError
        When the fake vehicle is not installed (``sitl`` package missing).
    """
    try:
        from sitl import FakeVehicle  # type: ignore[attr-defined]
    except ImportError as exc:
        raise RuntimeError("the bundled fake vehicle (sitl.FakeVehicle) is not available: "
                           f"{exc}; pass --connect URL to fly a running PX4 SITL") from None
    vehicle = FakeVehicle(cfg, urls=["udpin://127.0.0.1:0"], speed="lockstep" if lockstep else 1.0,
                          inner=inner or "px4", scenario=scenario, seed=seed, lockstep_period=lockstep_period,
                          signing=signing, smc_gains=smc_gains, airframe=airframe,
                          ekf_position_error=ekf_position_error, log_dir=log_dir)
    await vehicle.start()
    port = vehicle.local_addresses[0][1]
    return vehicle, f"udpout://127.0.0.1:{port}"


async def fly_fake_vehicle(req, cfg, *, lockstep: bool = True, inner: str | None = None,
                           airframe: Any = None, emulate_ekf_error: bool = True, vehicle_log_dir: Any = None):
    """Fly ``req`` (a :class:`~px4_smc.offboard.flight.FlightRequest`) against the bundled fake vehicle.

    The vehicle runs in this event loop on a free loopback port with the scenario's wind and
    disturbances and ``req.seed``; the node flies it through
    :func:`px4_smc.offboard.flight.run_flight` (``req.node.url`` is replaced by the vehicle's).

    Parameters
    ----------
    lockstep : bool
        The vehicle's clock: lockstep (as fast as the node answers) or real time.
    inner : str, optional
        Its inner loop (``px4`` by default, ``smc``: the SMC's attitude law, with the gain
        file's own gains when ``req.controller`` is ``smc``, as ``simulate --inner smc``).
    airframe : str, Px4Airframe, optional
        A PX4 airframe to fly instead of the paper's plant. A shipped airframe whose profile models
        EKF2's position error (jmavsim_iris) reports its estimate with EKF2's error in it, as PX4 SITL
        does: its ``configs/px4_ekf2/`` emulation (:class:`sitl.estimation.Ekf2Error`, position and
        velocity driven by the true motion) or else the profile's model taken the other way
        (:class:`sitl.estimation.Ekf2PositionError`), and the node's correction follows
        ``req.node.position_correction`` as on PX4; otherwise the vehicle reports its state without
        that error and the correction is off unless asked for.
    emulate_ekf_error : bool
        False: never put EKF2's error into the report (the loop as ``simulate --airframe`` flies it).
    vehicle_log_dir : path-like, optional
        The vehicle's own ULog goes there (``vehicle_local_position`` and its ground truth, as PX4 SITL
        logs them: ``scripts/compare_fake_sitl_step.py`` reads it). Default: none.

    Returns
    -------
    (FlightResult, dict)
        As :func:`~px4_smc.offboard.flight.run_flight`.
    """
    from ..model.px4_airframe import Px4Airframe, load_airframe
    from ..offboard import flight
    from ..offboard.node import UNUSED_STREAMS
    from ..offboard.profile import AIRFRAME_PROFILES, load_profile, smc_gains_for

    inner_gains = None
    if inner == "smc" and req.controller == "smc":
        inner_gains = smc_gains_for(req.gains.gains, cfg.vehicle)
    node = req.node
    ekf_error = None
    if airframe is not None:
        af = airframe if isinstance(airframe, Px4Airframe) else load_airframe(airframe)
        airframe = af
        if emulate_ekf_error and af.name in AIRFRAME_PROFILES:
            from sitl.estimation import load_ekf2_emulation

            # EKF2's error as a response to the true motion (configs/px4_ekf2/), else the node's model inverted
            model = load_ekf2_emulation(af.name) or load_profile(AIRFRAME_PROFILES[af.name]).ekf_position_error
            ekf_error = model if model.active else None
    vehicle, url = await start_fake_vehicle(cfg, req.scenario, seed=req.seed, lockstep=lockstep, inner=inner,
                                            lockstep_period=1.0 / node.telemetry_rate_hz, signing=node.signing,
                                            smc_gains=inner_gains, airframe=airframe, ekf_position_error=ekf_error,
                                            log_dir=vehicle_log_dir)
    node = replace(node, url=url, lockstep_answer=lockstep)
    if node.position_correction is None and ekf_error is None:  # no EKF2 error in what it reports: nothing to add
        node = replace(node, position_correction=False)
    if lockstep and not node.stop_streams:
        # nothing reads them: they would only cost the vehicle and the node time per frame
        node = replace(node, stop_streams=UNUSED_STREAMS)
    if lockstep and not node.landing_telemetry_hz:
        # the landing is the vehicle's (AUTO.LAND): 10 Hz to watch it, in frames 10x as long
        node = replace(node, landing_telemetry_hz=10.0)
    try:
        result, scored = await flight.run_flight(replace(req, node=node), cfg)
    finally:
        await vehicle.stop()
    return result, scored


def _cmd(args: argparse.Namespace) -> int:
    from ..offboard import flight
    from ..offboard.flight import FlightRequest
    from ..offboard.node import NodeConfig
    from ..offboard.telemetry_gaps import GapWatch
    from ..offboard.profile import load_profile
    from ..offboard.supervisor import SafetyLimits

    cfg = config_from_args(args, [f"simulation.estimator={args.estimator}"] if args.estimator else [])
    signing = signing_from_args(args)
    if args.connect is not None:
        check_bind(args.connect, args.allow_remote, "--connect")
    sc = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise UserError("--duration: expected a value > 0")
        sc = replace(sc, duration=args.duration)
    fake = args.connect is None
    if args.vehicle_log is not None and not fake:
        raise UserError("--vehicle-log: the fake vehicle's own log; with --connect the vehicle (PX4) writes its own")
    airframe = None
    if args.airframe is not None:
        if not fake:
            raise UserError("--airframe: chooses the fake vehicle's airframe; with --connect the vehicle is the "
                            "one connected (choose the node's model with --vehicle)")
        if args.inner == "smc":
            raise UserError("--airframe: flies PX4's inner loop (--inner px4), not --inner smc")
        from ..model.px4_airframe import load_airframe

        airframe = load_airframe(args.airframe)
    if args.vehicle is None and airframe is not None:
        from ..offboard.profile import profile_for_airframe

        profile = profile_for_airframe(airframe)
    else:
        profile = load_profile(args.vehicle or ("paper" if fake else "px4_sih_quadx"))
    gains = None
    if args.controller != "px4-position":
        from .common import resolve_gains

        px4_gains = _px4_gains(args, profile, airframe)
        gains = resolve_gains(args.controller, str(px4_gains) if px4_gains is not None else args.gains)
    try:
        limits = SafetyLimits(tilt_max_deg=args.tilt_max, geofence_min=tuple(args.geofence[:3]),
                              geofence_max=tuple(args.geofence[3:]), failsafe_action=args.failsafe)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    seed = cfg.simulation.seed if args.seed is None else args.seed
    out = Path(args.out) if args.out else None
    log_path = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        log_path = str(out / f"{sc.name}_{args.controller}_node.ulg")
    node = NodeConfig(url=args.connect or "", target=_target(args.target), telemetry_rate_hz=args.rate,
                      position_source="odometry" if args.odometry else "local_position",
                      log_path=log_path, land=not args.no_land, signing=signing,
                      delay_compensation=delay_compensation_for(args), yaw_law=args.yaw, origin=args.origin,
                      yaw_feedforward=args.yaw_feedforward, velocity_blend_s=args.velocity_blend,
                      position_correction=args.position_correction,
                      gap_watch=GapWatch() if args.gap_fallback else None)
    req = FlightRequest(scenario=sc, controller=args.controller, gains=gains, profile=profile, node=node,
                        limits=limits, seed=seed, allow_unstable=args.allow_unstable_gains)
    if args.sched_fifo:
        _sched_fifo(args.sched_fifo, fake and args.lockstep)
    import gc

    gc.freeze()  # start-up objects out of the collector's way: fewer ms-long pauses in the control callback
    gc.set_threshold(20000, 20, 20)
    try:
        if fake:
            result, scored = asyncio.run(fly_fake_vehicle(req, cfg, lockstep=args.lockstep, inner=args.inner,
                                                          airframe=airframe, vehicle_log_dir=args.vehicle_log))
        else:
            result, scored = asyncio.run(flight.run_flight(req, cfg))
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
    except (TimeoutError, OSError) as exc:
        why = str(exc) or (f"no HEARTBEAT or telemetry from the autopilot within {node.connect_timeout_s:g} s "
                           "(is it sending to this address?)")
        raise UserError(f"{args.connect or 'fake vehicle'}: {why}") from None
    scored["extras"]["delay_compensation"] = node.delay_compensation
    if airframe is not None:
        scored["extras"]["airframe"] = airframe.name
    if log_path:
        scored["extras"]["node_ulog"] = log_path
    if out is not None:
        from ..io_util import atomic_write_text

        atomic_write_text(out / f"{sc.name}_{args.controller}_fly.json",
                          json.dumps(scored, indent=2, allow_nan=False) + "\n")
    if args.json:
        print(json.dumps(scored, indent=2, allow_nan=False))
    else:
        print(format_table([scored]))
    if result.stats.get("fallbacks", 0):
        print(f"px4-smc: telemetry thin: PX4's position controller flew {result.stats['fallback_s']:.1f} s of the "
              f"scenario in {result.stats['fallbacks']} fall-back(s) (the metrics are partly PX4's)", file=sys.stderr)
    if not result.completed:
        print(f"px4-smc: flight not completed: {result.reason}", file=sys.stderr)
        return 1
    return 0

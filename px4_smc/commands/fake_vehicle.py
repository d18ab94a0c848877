"""``px4-smc fake-vehicle``: run the bundled MAVLink fake PX4 vehicle (sitl/) until interrupted.

Defaults are PX4 SITL's: ``udpout://127.0.0.1:14540`` sent from local port 14580 (the
offboard API link) and ``udpout://127.0.0.1:14550`` from 18570 (the ground station),
both on loopback; ``--mavlink`` (repeatable) replaces them.
"""

from __future__ import annotations

import argparse
import asyncio
import signal

from .common import UserError, add_config_args, config_from_args, number

__all__ = ["register"]


def _speed(text: str):
    if text == "lockstep":
        return text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError("expected a number > 0 or 'lockstep'") from None
    if not v > 0:
        raise argparse.ArgumentTypeError("expected a number > 0 or 'lockstep'")
    return v


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fake-vehicle", help="run the MAVLink fake PX4 vehicle (stands in for PX4 SITL)",
        description="A fake PX4 multicopter on the paper's plant that MAVSDK and pymavlink clients fly "
        "unchanged: HEARTBEAT, PX4 modes and OFFBOARD rules, telemetry streams, parameters, ULog.")
    p.add_argument("--mavlink", metavar="URL", action="append", default=[],
                   help="link URL (repeatable), e.g. udpout://127.0.0.1:14540?bind=127.0.0.1:14580, "
                        "udpin://127.0.0.1:14560, tcpin://127.0.0.1:5760 (default: PX4 SITL's two links)")
    p.add_argument("--gcs", metavar="URL", action="append", default=[],
                   help="a link (repeatable) with PX4's ground-station stream rates (VFR_HUD, GPS_RAW_INT 1 Hz, ...) "
                        "on any port, e.g. udpout://127.0.0.1:14650 for MAVProxy or QGroundControl (by default only "
                        "a link to port 14550 gets them)")
    p.add_argument("--speed", type=_speed, default=1.0,
                   help="1 (real time, default), N (N times faster) or lockstep")
    p.add_argument("--inner", choices=("px4", "smc"), default="px4",
                   help="onboard attitude loop: PX4 attitude P + rate PID (default) or the paper's SMC + DOBs")
    p.add_argument("--airframe", metavar="NAME|FILE",
                   help="fly a PX4 SITL airframe instead of the paper's plant: jmavsim_iris | sih_quadx "
                        "(configs/px4_airframes/) or an airframe YAML: its vehicle, PX4's logged inner-loop "
                        "parameters and control allocation, rotor lag (with --inner px4)")
    p.add_argument("--scenario", help="scenario name or YAML path: its wind and disturbances")
    p.add_argument("--gains", default="paper", help="SMC gains for --inner smc: paper | tuned | FILE")
    p.add_argument("--seed", type=number(int, ge=0), help="noise seed (default simulation.seed)")
    p.add_argument("--log", metavar="DIR", help="write one ULog per flight here")
    p.add_argument("--lockstep-period", type=number(gt=0), default=0.02, help="lockstep frame (s, default 0.02)")
    p.add_argument("--physics", choices=("compiled", "reference"), default="compiled",
                   help="plant and inner loop on the numba-compiled kernels (default) or the readable "
                        "reference path (the same flight, slower; for benchmarks and checks)")
    p.add_argument("--duration", type=number(ge=0), help="stop after this much simulation time (s)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key file (32 raw bytes or 64 hex characters; never on the command "
                        "line): sign every link, reject unsigned or wrongly signed frames")
    p.add_argument("--control-from", metavar="SYS/COMP", action="append", default=None,
                   help="accept commands, setpoints and parameter writes only from these ids (repeatable; "
                        "COMP 0 = any component of SYS; default: from anyone, as PX4)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow --mavlink URLs that bind beyond loopback (e.g. udpin://0.0.0.0:14560)")
    add_config_args(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    cfg = config_from_args(args)
    from sitl.vehicle import DEFAULT_URLS, FakeVehicle

    scenario = None
    if args.scenario:
        from ..scenarios import load_scenario

        scenario = load_scenario(args.scenario)
    gains = None
    if args.inner == "smc":
        from ..config import build, read_yaml
        from ..control.smc import SmcGains
        from ..gains import gain_path

        path = gain_path("smc", args.gains)
        if args.gains == "tuned" and not path.exists():
            path = gain_path("smc", "paper")
        data = read_yaml(path)
        gains = build(SmcGains, data.get("gains") if isinstance(data, dict) else None, str(path), "gains")
    from .fly import _target, check_bind, signing_from_args

    urls = (args.mavlink or ([] if args.gcs else list(DEFAULT_URLS))) + [u for u in args.gcs if u not in args.mavlink]
    for url in urls:
        check_bind(url, args.allow_remote, "--mavlink")
    signing = signing_from_args(args)
    try:
        control_from = None if args.control_from is None else [_target(t) for t in args.control_from]
    except UserError as exc:
        raise UserError(str(exc).replace("--target", "--control-from", 1)) from None
    try:
        vehicle = FakeVehicle(cfg, urls=urls, speed=args.speed, inner=args.inner, scenario=scenario,
                              seed=args.seed, log_dir=args.log, lockstep_period=args.lockstep_period,
                              smc_gains=gains, signing=signing, control_from=control_from,
                              physics=args.physics, airframe=args.airframe, gcs_urls=args.gcs)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return asyncio.run(_serve(vehicle, args.duration))


async def _serve(vehicle, duration) -> int:
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, stop.set)
        except (NotImplementedError, RuntimeError):  # pragma: no cover
            pass
    try:
        await vehicle.start()
    except OSError as exc:
        raise UserError(f"--mavlink: cannot open link: {exc}") from None
    addrs = ", ".join(f"{ep.url} (local {a[0]}:{a[1]})" if isinstance(a, tuple) else ep.url
                      for ep, a in zip(vehicle.endpoints, vehicle.local_addresses))
    print(f"fake vehicle up: {addrs}; speed {'lockstep' if vehicle.lockstep else vehicle.speed}", flush=True)
    try:
        while not stop.is_set():
            if duration is not None and vehicle.core.t >= duration:
                break
            try:
                await asyncio.wait_for(stop.wait(), 0.05)
            except asyncio.TimeoutError:
                pass
    finally:
        await vehicle.stop()
    return 0

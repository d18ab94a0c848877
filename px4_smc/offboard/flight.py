"""One whole flight over MAVLink -> the metrics schema of ``px4-smc simulate --json``.

:func:`run_flight` builds the controller for a vehicle profile, optionally starts the
bundled fake vehicle (``sitl.FakeVehicle``) as a task in the same event loop on a free
loopback port, flies the scenario with an :class:`~px4_smc.offboard.node.OffboardNode`
and scores what the node saw with :func:`px4_smc.scoring.score_flight`.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..params import Config
from ..scenarios import Scenario
from ..scoring import score_flight
from ..gains import controllers
from .laws import build_position_law, build_yaw_reference
from .node import UNUSED_STREAMS, FlightResult, NodeConfig, OffboardNode
from .profile import VehicleProfile, smc_gains_for
from .supervisor import SafetyLimits

__all__ = ["FlightRequest", "run_flight", "score_result", "start_fake_vehicle"]


@dataclass(frozen=True)
class FlightRequest:
    """What to fly.

    Attributes
    ----------
    scenario : Scenario
    controller : str
        ``smc``, ``pid-position``, ``pid-rate`` (node-side outer loop) or
        ``px4-position`` (position setpoints to PX4's own controller).
    gains : LoadedGains or None
        Not used by ``px4-position``.
    profile : VehicleProfile
    node : NodeConfig
        ``url`` is ignored when the fake vehicle is started here.
    limits : SafetyLimits
    seed : int
    fake_vehicle : bool
        Start the bundled fake vehicle in this event loop.
    lockstep : bool
        Fake vehicle clock: lockstep (as fast as the node answers) or real time.
    inner : str or None
        Fake vehicle inner loop (e.g. ``px4``); None = its default.
    allow_unstable : bool
    airframe : str, Px4Airframe or None
        The PX4 airframe the fake vehicle flies (``sitl.VehicleCore(airframe=...)``); None = the paper's plant.
    """

    scenario: Scenario
    controller: str
    gains: Any
    profile: VehicleProfile
    node: NodeConfig
    limits: SafetyLimits
    seed: int = 0
    fake_vehicle: bool = True
    lockstep: bool = True
    inner: str | None = None
    allow_unstable: bool = False
    airframe: Any = None


async def start_fake_vehicle(cfg: Config, scenario: Scenario, *, seed: int, lockstep: bool, inner: str | None,
                             lockstep_period: float = 0.01, signing: Any = None,
                             smc_gains: Any = None, airframe: Any = None) -> tuple[Any, str]:
    """Start ``sitl.FakeVehicle`` on a free loopback UDP port (it listens, the node sends first).

    ``lockstep_period`` (s) is the vehicle's frame: one frame per telemetry period
    (100 Hz) keeps one control step per frame. ``signing`` (a SigningConfig) signs
    the vehicle's link with the node's key. ``smc_gains`` (SmcGains): the attitude
    law's gains with ``inner="smc"`` (None: Table 7's). ``airframe``: a PX4 airframe to fly
    instead of the paper's plant (name, file or Px4Airframe).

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
                          signing=signing, smc_gains=smc_gains, airframe=airframe)
    await vehicle.start()
    port = vehicle.local_addresses[0][1]
    return vehicle, f"udpout://127.0.0.1:{port}"


async def run_flight(req: FlightRequest, cfg: Config) -> tuple[FlightResult, dict[str, Any]]:
    """Fly ``req`` and score it.

    Returns
    -------
    (FlightResult, dict)
        The node's result and the scored metrics (``px4-smc simulate --json`` schema,
        with ``extras.link``, ``extras.reason``, latency and speed figures).
    """
    law = None
    mode = "attitude"
    if req.controller in controllers():
        law = build_position_law(req.controller, req.gains, cfg, req.profile, allow_unstable=req.allow_unstable)
    elif req.controller == "px4-position":
        mode = "position"
    else:
        raise ValueError(f"controller: expected one of {', '.join((*controllers(), 'px4-position'))}, "
                         f"got {req.controller!r}")
    vehicle = None
    node_cfg = req.node
    if req.fake_vehicle:
        # --inner smc with the SMC flies the gain file's own attitude law, as `simulate --inner smc` does
        inner_gains = None
        if req.inner == "smc" and req.controller == "smc":
            inner_gains = smc_gains_for(req.gains.gains, cfg.vehicle)
        vehicle, url = await start_fake_vehicle(cfg, req.scenario, seed=req.seed, lockstep=req.lockstep,
                                                inner=req.inner, lockstep_period=1.0 / node_cfg.telemetry_rate_hz,
                                                signing=node_cfg.signing, smc_gains=inner_gains,
                                                airframe=req.airframe)
        node_cfg = replace(node_cfg, url=url, lockstep_answer=req.lockstep)
        if req.lockstep and not node_cfg.stop_streams:
            # nothing reads them: they would only cost the vehicle and the node time per frame
            node_cfg = replace(node_cfg, stop_streams=UNUSED_STREAMS)
    yaw_ref = build_yaw_reference(req.controller, req.gains, cfg, req.profile) if law is not None else None
    node = OffboardNode(node_cfg, req.scenario, req.profile, req.limits, law, gravity=cfg.home.gravity,
                        mode=mode, controller_name=req.controller, yaw_reference=yaw_ref)
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    try:
        result = await node.run()
    finally:
        if vehicle is not None:
            await vehicle.stop()
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    scored = score_result(req, result)
    ex = scored["extras"]
    ex["wall_time_s"] = wall
    ex["cpu_time_s"] = cpu
    flown = float(result.record.t[-1]) if result.record.t else 0.0
    ex["speed_vs_real_time"] = flown / wall if wall > 0 else None
    if vehicle is not None:
        truth = getattr(vehicle, "flight_truth", None)
        if callable(truth):
            ex["vehicle"] = "fake"
    return result, scored


def score_result(req: FlightRequest, result: FlightResult) -> dict[str, Any]:
    """Score what the node saw (telemetry estimate) with the same code as ``simulate``."""
    a = result.record.arrays()
    if len(a["t"]) < 2:
        scored = {"scenario": req.scenario.name, "controller": req.controller, "seed": req.seed, "axes": {},
                  "extras": {"diverged": True, "duration_s": 0.0}}
    else:
        obs = {k: np.asarray(v, dtype=float) for k, v in result.record.outputs.items()}
        scored = score_flight(req.scenario, a["t"], a["position"], a["euler"][:, 2], a["setpoint"],
                              controller=req.controller, seed=req.seed, observers=obs,
                              diverged=not result.completed)
    ex = scored["extras"]
    ex["link"] = "mavlink"
    ex["estimator"] = "vehicle telemetry"
    ex["vehicle_profile"] = req.profile.name
    ex["reason"] = result.reason
    ex["final_mode"] = result.final_mode
    ex["armed_at_exit"] = result.armed
    lat = a["latency_ns"]
    if len(lat):
        ex["latency_p50_us"] = float(np.percentile(lat, 50) / 1e3)
        ex["latency_p99_us"] = float(np.percentile(lat, 99) / 1e3)
    ex["setpoints"] = len(a["t"])
    ex["telemetry_dropped"] = result.stats.get("telemetry_dropped", 0)
    ex["supervisor_corrections"] = result.stats.get("supervisor_flags", 0)
    for k, v in result.params.items():
        ex[f"param_{k}"] = v if math.isfinite(v) else None
    if req.gains is not None and req.controller != "px4-position":
        ex["gains"] = req.gains.source or req.gains.path
    return scored


def run_flight_sync(req: FlightRequest, cfg: Config) -> tuple[FlightResult, dict[str, Any]]:
    """:func:`run_flight` in a fresh event loop (Ctrl-C cancels the flight: the node lands and disarms)."""
    return asyncio.run(run_flight(req, cfg))

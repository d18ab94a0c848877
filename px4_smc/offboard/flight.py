"""One whole flight over MAVLink -> the metrics schema of ``px4-smc simulate --json``.

:func:`run_flight` builds the controller for a vehicle profile, flies the scenario with an
:class:`~px4_smc.offboard.node.OffboardNode` to the vehicle at ``NodeConfig.url`` and scores
what the node saw with :func:`px4_smc.scoring.score_flight`. Which vehicle that is (PX4 SITL,
a real PX4, the bundled fake vehicle) is the caller's: ``px4-smc fly`` starts the fake one
(:func:`px4_smc.commands.fly.fly_fake_vehicle`); the library knows no test double.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import Config
from ..scenarios import Scenario
from ..scoring import score_flight
from ..gains import controllers
from .laws import build_position_law, build_yaw_reference
from .node import FlightResult, NodeConfig, OffboardNode
from .profile import VehicleProfile
from .supervisor import SafetyLimits

__all__ = ["FlightRequest", "run_flight", "run_flight_sync", "score_result"]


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
        ``url`` is the vehicle's.
    limits : SafetyLimits
    seed : int
        The scenario's noise seed (a fake vehicle's; reported in the metrics).
    allow_unstable : bool
    """

    scenario: Scenario
    controller: str
    gains: Any
    profile: VehicleProfile
    node: NodeConfig
    limits: SafetyLimits
    seed: int = 0
    allow_unstable: bool = False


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
    yaw_ref = build_yaw_reference(req.controller, req.gains, cfg, req.profile) if law is not None else None
    node = OffboardNode(req.node, req.scenario, req.profile, req.limits, law, gravity=cfg.home.gravity,
                        mode=mode, controller_name=req.controller, yaw_reference=yaw_ref)
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    result = await node.run()
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    scored = score_result(req, result)
    ex = scored["extras"]
    ex["wall_time_s"] = wall
    ex["cpu_time_s"] = cpu
    flown = float(result.record.t[-1]) if result.record.t else 0.0
    ex["speed_vs_real_time"] = flown / wall if wall > 0 else None
    return result, scored


def score_result(req: FlightRequest, result: FlightResult) -> dict[str, Any]:
    """Score what the node saw (telemetry estimate) with the same code as ``simulate``."""
    a = result.record.arrays()
    if len(a["t"]) < 2:
        scored = {"scenario": req.scenario.name, "controller": req.controller, "seed": req.seed, "axes": {},
                  "extras": {"diverged": True, "duration_s": 0.0}}
    else:
        obs = {k: np.asarray(v, dtype=float) for k, v in result.record.outputs.items()}
        tilt = tau = None
        if req.controller in controllers():
            # the chattering measures (docs/metrics.md) on what the node sent: its roll and pitch setpoints;
            # of the virtual controls only the law's tau_T leaves the node (PX4 makes the torques), so the
            # torque channels are held at 0 and count neither variation nor limit
            sent = a["sent"]
            tilt = sent[:, 0:2]
            tau = np.column_stack([sent[:, 4], np.zeros((len(sent), 3))])
        scored = score_flight(req.scenario, a["t"], a["position"], a["euler"][:, 2], a["setpoint"],
                              controller=req.controller, seed=req.seed, observers=obs,
                              diverged=not result.completed, tilt_cmd=tilt, tau=tau,
                              tilt_limit_deg=req.limits.tilt_max_deg if req.limits is not None else None)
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
    # thin telemetry: PX4's position controller flew this long (NodeConfig.gap_watch); not the law's metrics then
    ex["fallbacks"] = result.stats.get("fallbacks", 0)
    ex["fallback_s"] = result.stats.get("fallback_s", 0.0)
    for k, v in result.params.items():
        ex[f"param_{k}"] = v if math.isfinite(v) else None
    if req.gains is not None and req.controller != "px4-position":
        ex["gains"] = req.gains.source or req.gains.path
    return scored


def run_flight_sync(req: FlightRequest, cfg: Config) -> tuple[FlightResult, dict[str, Any]]:
    """:func:`run_flight` in a fresh event loop (Ctrl-C cancels the flight: the node lands and disarms)."""
    return asyncio.run(run_flight(req, cfg))

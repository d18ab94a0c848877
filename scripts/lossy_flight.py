#!/usr/bin/env python3
"""Fly the offboard node against the fake vehicle through `sitl.faultproxy` and score the flight.

    node (udpout) <-> FaultProxy (loopback, free port) <-> FakeVehicle (udpin://127.0.0.1:0)

The vehicle runs in real time: lockstep would hide the delay (the vehicle's
clock waits for the node's answer, so a wall-clock delay costs no simulation
time) and a lost frame mark stalls it for ``lockstep_timeout``.  The clean
reference is flown in lockstep (same physics, same seed; its Ts equals the
real-time clean run's to the millisecond).

The scenario is the step profile shortened so that it runs in ~10 s of wall
time: rise to 5 m at 0.5 s, x and y 0 -> 4 m at 3 s (Table 7's x settles in
about 4 s, as in the full profile).

    python scripts/lossy_flight.py --loss 0.2 --delay 0.05 --jitter 0.025     # issue 9's figure
    python scripts/lossy_flight.py --sweep                                     # delay margin
    python scripts/lossy_flight.py --delay-compensation auto                   # with state prediction

Prints Ts of x and y, clean and impaired, their ratio, and the proxy's counters.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

from px4_smc.commands.common import OneLineParser, number  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

__all__ = ["short_step", "fly_through_proxy", "FlightOutcome"]


def short_step(duration: float = 10.0, z: float = -5.0, t_xy: float = 3.0):
    """The step scenario, shortened (see the module docstring)."""
    from px4_smc.scenarios import RefTerm, load_scenario

    sc = load_scenario("step")
    return dataclasses.replace(sc, duration=duration, z=(RefTerm("step", 0.5, z),),
                               x=(RefTerm("step", t_xy, 4.0),), y=(RefTerm("step", t_xy, 4.0),), yaw=())


@dataclasses.dataclass
class FlightOutcome:
    result: Any
    scored: dict
    proxy: dict | None
    vehicle: Any
    wall_s: float

    def ts(self, axis: str) -> float | None:
        return self.scored["axes"].get(axis, {}).get("settling_time_s")


async def fly_through_proxy(scenario=None, *, proxy_kw: dict | None = None, lockstep: bool = False, seed: int = 0,
                            node_kw: dict | None = None, limits=None, during=None, cfg=None,
                            vehicle_kw: dict | None = None, gains: str = "paper",
                            speed: float | None = None, profile: str = "paper") -> FlightOutcome:
    """One flight; ``proxy_kw=None`` flies without the proxy.

    ``during(node, vehicle, proxy)`` (a coroutine function), if given, runs beside the flight.
    ``gains``: ``paper`` (Table 7, the default the robustness figures were measured with), ``tuned`` or a file.
    ``speed``: the fake vehicle's clock in real time (e.g. 0.7: slower than the node's), instead of 1 or lockstep.
    ``profile``: the node's vehicle profile (``paper``; ``jmavsim_iris`` with ``vehicle_kw={"airframe": "jmavsim_iris"}``).
    """
    from px4_smc.config import load_config
    from px4_smc.commands.common import resolve_gains
    from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile
    from px4_smc.offboard.flight import FlightRequest, score_result
    from sitl import FakeVehicle
    from sitl.faultproxy import FaultProxy

    cfg = cfg or load_config()
    sc = scenario or short_step()
    prof = load_profile(profile)
    gains = resolve_gains("smc", gains)
    limits = limits or SafetyLimits()
    v = FakeVehicle(cfg, urls=["udpin://127.0.0.1:0"], speed="lockstep" if lockstep else (speed or 1.0), inner="px4",
                    scenario=sc, seed=seed, lockstep_period=0.01, **(vehicle_kw or {}))
    await v.start()
    proxy = None
    try:
        port = v.local_addresses[0][1]
        if proxy_kw is not None:
            proxy = await FaultProxy(0, ("127.0.0.1", port), **proxy_kw).start()
            port = proxy.listen_port
        law = build_position_law("smc", gains, cfg, prof)
        nc = NodeConfig(**{"url": f"udpout://127.0.0.1:{port}", "land_timeout_s": 30.0, "connect_timeout_s": 10.0,
                           "lockstep_answer": lockstep, "land": False, **(node_kw or {})})
        node = OffboardNode(nc, sc, prof, limits, law, gravity=cfg.home.gravity)
        t0 = time.perf_counter()
        side = asyncio.ensure_future(during(node, v, proxy)) if during is not None else None
        try:
            result = await node.run()
        finally:
            if side is not None:
                try:
                    await asyncio.wait_for(side, 30.0)
                except Exception:
                    side.cancel()
                    raise
        wall = time.perf_counter() - t0
    finally:
        await v.stop()
        if proxy is not None:
            proxy.close()
    req = FlightRequest(scenario=sc, controller="smc", gains=gains, profile=prof, node=nc, limits=limits, seed=seed)
    return FlightOutcome(result, score_result(req, result), proxy.stats.as_dict() if proxy else None, v, wall)


async def _compare(args) -> dict:
    sc = short_step(args.duration)
    clean = await fly_through_proxy(sc, lockstep=True, seed=args.seed, gains=args.gains)
    kw = dict(loss=args.loss, delay=args.delay, jitter=args.jitter, duplicate=args.duplicate, reorder=args.reorder,
              seed=args.seed)
    lossy = await fly_through_proxy(sc, proxy_kw=kw, seed=args.seed,
                                    node_kw={"delay_compensation": args.delay_compensation}, gains=args.gains)
    out = {"impairment": kw, "delay_compensation": args.delay_compensation, "completed": lossy.result.completed,
           "reason": lossy.result.reason}
    for ax in ("x", "y"):
        a, b = clean.ts(ax), lossy.ts(ax)
        out[f"ts_{ax}_clean_s"] = a
        out[f"ts_{ax}_impaired_s"] = b
        out[f"ts_{ax}_ratio"] = (b / a) if a and b else None
        out[f"mp_{ax}_impaired_pct"] = lossy.scored["axes"][ax]["overshoot_pct"]
    out["steps"] = lossy.result.stats["steps"]
    out["telemetry_dropped"] = lossy.result.stats["telemetry_dropped"]
    if "delay_horizon_s_sum" in lossy.result.stats:
        out["mean_prediction_horizon_s"] = lossy.result.stats["delay_horizon_s_sum"] / max(1, out["steps"])
    out["proxy"] = lossy.proxy
    out["wall_s"] = round(lossy.wall_s, 1)
    return out


def main(argv=None) -> int:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--loss", type=number(ge=0, le=1), default=0.2)
    p.add_argument("--delay", type=number(ge=0, le=5), default=0.05)
    p.add_argument("--jitter", type=number(ge=0, le=5), default=0.025)
    p.add_argument("--duplicate", type=number(ge=0, le=1), default=0.0)
    p.add_argument("--reorder", type=number(ge=0, le=1), default=0.0)
    p.add_argument("--duration", type=number(gt=0, le=3600), default=10.0)
    p.add_argument("--seed", type=number(int, ge=0), default=1)
    p.add_argument("--delay-compensation", choices=("off", "auto"), default="off",
                   help="the node's state prediction over the estimated round trip (NodeConfig.delay_compensation)")
    p.add_argument("--gains", default="paper", help="SMC gains: paper (Table 7, default), tuned or a FILE")
    p.add_argument("--sweep", action="store_true", help="one-way delays 0..50 ms, no jitter, no loss")
    args = p.parse_args(argv)
    from px4_smc.commands.common import UserError
    from px4_smc.config import ConfigError

    try:
        return _main(args)
    except (UserError, ConfigError) as exc:
        print(f"lossy_flight: {exc}", file=sys.stderr)
        return 2


def _main(args) -> int:
    if args.sweep:
        for d in (0.0, 0.01, 0.02, 0.03, 0.035, 0.04, 0.05):
            args.loss, args.delay, args.jitter = 0.0, d, 0.0
            r = asyncio.run(_compare(args))
            print(f"one-way delay {d * 1e3:4.0f} ms: Ts x {r['ts_x_impaired_s']}, y {r['ts_y_impaired_s']} "
                  f"(clean {r['ts_x_clean_s']:.3f}, {r['ts_y_clean_s']:.3f}); Mp x {r['mp_x_impaired_pct']:.1f} %",
                  flush=True)
        return 0
    r = asyncio.run(_compare(args))
    print(json.dumps(r, indent=2))
    ok = r["completed"] and all(r[f"ts_{a}_ratio"] is not None and r[f"ts_{a}_ratio"] <= 1.5 for a in "xy")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""Set the paper's vehicle (Table 5) and steady wind (Table 3) on a running PX4 SIH over MAVLink.

This helper never downloads, builds or starts PX4: start PX4 SITL as PX4's own
documentation says (``make px4_sitl sihsim_quadx`` for SIH), then::

    python -m sitl.px4_params --connect udpin://127.0.0.1:14540            # set and verify
    python -m sitl.px4_params --dry-run                                   # just print the table

Mapping (pure, :func:`sih_params`):

=================  ==============================  ===========================================
PX4 parameter      value                           from
=================  ==============================  ===========================================
SIH_MASS           m                               Table 5
SIH_IXX/IYY/IZZ    Jx, Jy, Jz                      Table 5
SIH_T_MAX          T_max (per rotor)               Table 5
SIH_Q_MAX          Q_max (per rotor)               Table 5
SIH_L_ROLL         l / sqrt(2)                     Table 5: roll moment arm of a quad X rotor
SIH_L_PITCH        l / sqrt(2)                     (same; PX4 >= 1.14 has the separate param)
SIH_KDV            K1 * v_ref                      K1 v|v| is quadratic, SIH's drag linear:
                                                   the secant at v_ref (default 2 m/s)
SIH_KDW            K2 * w_ref                      same for rotation (K2 = 0 in Table 5)
SIH_WIND_N/E       Table 3 N-SET, E-SET            steady wind only
MPC_THR_HOVER      m g / (4 T_max)                 eq. (5): hover thrust of the paper's vehicle
=================  ==============================  ===========================================

Not mappable: the wind's D-SET and its random deviations (SIH has no gust model),
the PWM range (PX4 normalises outputs), Table 1's noise (SIH's own sensor models;
jMAVSim's defaults already equal Table 1), Table 2's field and Table 4's home
(PX4's world magnetic model and PX4_HOME_LAT/LON/ALT environment variables).
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["sih_params", "set_params", "main"]


def sih_params(cfg, *, v_ref: float = 2.0, w_ref: float = 5.0) -> dict[str, float]:
    """PX4 parameter -> value for the configured vehicle (Table 5) and steady wind (Table 3).

    Parameters
    ----------
    cfg : px4_smc.params.Config
    v_ref : float
        Speed (m/s) at which the linear SIH drag equals the quadratic K1 v|v|.
    w_ref : float
        Body rate (rad/s) at which SIH_KDW equals K2 w|w|.
    """
    v, w = cfg.plant, cfg.wind  # SIH_*: the simulated vehicle
    arm = v.arm_length / math.sqrt(2.0)
    return {
        "SIH_MASS": v.mass,
        "SIH_IXX": v.Jx,
        "SIH_IYY": v.Jy,
        "SIH_IZZ": v.Jz,
        "SIH_T_MAX": v.T_max,
        "SIH_Q_MAX": v.Q_max,
        "SIH_L_ROLL": arm,
        "SIH_L_PITCH": arm,
        "SIH_KDV": v.K1 * v_ref,
        "SIH_KDW": v.K2 * w_ref,
        "SIH_WIND_N": w.north,
        "SIH_WIND_E": w.east,
        "MPC_THR_HOVER": v.mass * cfg.home.gravity / (4.0 * v.T_max),
    }


async def set_params(url: str, values: dict[str, float], *, target=(1, 1), timeout: float = 1.0,
                     retries: int = 3) -> dict[str, float | None]:
    """PARAM_SET each value and wait for PX4's PARAM_VALUE echo.

    Returns
    -------
    dict
        Parameter -> value PX4 reports afterwards (None: no answer, e.g. the
        parameter does not exist in this PX4 build).
    """
    from px4_smc.link import open_connection, wait_heartbeat

    conn = await open_connection(url, source_system=245, source_component=190)
    out: dict[str, float | None] = {}
    try:
        hb = await wait_heartbeat(conn, timeout=10.0, from_system=target[0] or None)
        target = (hb.get_srcSystem(), hb.get_srcComponent())
        q = conn.subscribe("PARAM_VALUE", maxsize=256)
        loop = asyncio.get_running_loop()
        for name, value in values.items():
            out[name] = None
            for _ in range(retries):
                conn.send(conn.mav.param_set_encode(target[0], target[1], name.encode(), float(value),
                                                    mavlink.MAV_PARAM_TYPE_REAL32))
                end = loop.time() + timeout
                got = None
                while (rem := end - loop.time()) > 0:
                    try:
                        msg = await asyncio.wait_for(q.get(), rem)
                    except TimeoutError:
                        break
                    pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
                    if pid.rstrip("\x00") == name:
                        got = float(msg.param_value)
                        break
                if got is not None:
                    out[name] = got
                    break
        conn.unsubscribe(q)
    finally:
        await conn.aclose()
    return out


def main(argv=None) -> int:
    """``python -m sitl.px4_params``: print, or set and verify, the SIH parameters."""
    from px4_smc.config import ConfigError, add_config_args, config_from_args

    p = argparse.ArgumentParser(prog="python -m sitl.px4_params", description=__doc__.split("\n\n")[0])
    p.add_argument("--connect", default="udpin://127.0.0.1:14540", help="PX4 SITL MAVLink URL")
    p.add_argument("--dry-run", action="store_true", help="print the values only")
    p.add_argument("--v-ref", type=float, default=2.0, help="speed where linear drag = K1 v|v| (m/s)")
    add_config_args(p)
    args = p.parse_args(argv)
    try:
        if not (math.isfinite(args.v_ref) and args.v_ref > 0):
            raise ValueError(f"--v-ref: expected a finite number > 0 (m/s), got {args.v_ref!r}")
        values = sih_params(config_from_args(args), v_ref=args.v_ref)
        if args.dry_run:
            for k, val in values.items():
                print(f"{k:14s} {val:.6g}")
            return 0
        got = asyncio.run(set_params(args.connect, values))
    except (ConfigError, ValueError, OSError) as exc:  # one line, exit 2, as px4-smc
        print(f"sitl.px4_params: {exc}", file=sys.stderr)
        return 2
    bad = 0
    for k, val in values.items():
        g = got.get(k)
        ok = g is not None and math.isclose(g, val, rel_tol=1e-5, abs_tol=1e-7)
        bad += not ok
        print(f"{k:14s} wanted {val:.6g}  PX4 {('-' if g is None else f'{g:.6g}')}  {'ok' if ok else 'NOT SET'}")
    print("note: SIH reads most SIH_* parameters at start; restart the SITL instance (params persist)",
          file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

#!/usr/bin/env python3
"""Tune the SMC yaw reference (a4, k7, and how PX4 is fed it) for a PX4 airframe, and write the result.

Against PX4 the node's yaw law does not apply torque: it shapes the yaw setpoint PX4's own yaw loop
tracks (px4_smc.control.yaw_reference). How fast that shape may be depends on PX4's yaw loop, which
the fake vehicle's airframes reproduce (docs/px4-sitl.md, "The fake vehicle as a PX4 predictor": yaw
of SIH and jMAVSim within 15 %). This script flies ``simulate --airframe`` (the one in-process loop
with the airframe's PX4 inner loop, the node's setpoints) on a short yaw-step flight for every (a4, k7,
authority, rate lead) of a grid, k8 re-derived from a4 (the section 2.2 equality), and keeps the one with
the shortest settling time (``--band``, 2 %) among those overshooting at most ``--mp-max`` per cent and
staying within ``--margin`` of the band once inside half of it. The authority and the rate lead are the
profile's ``yaw_authority`` and ``yaw_rate_lead_s`` (px4_smc.offboard.laws.build_yaw_reference; one value
each by default: the profile's). The outer (position) gains are not touched: only the yaw reference uses
a4, k7, k8 against PX4.

Example::

    python scripts/tune_yaw_reference.py --airframe sih_quadx --gains configs/gains/smc_px4_sih_quadx.yaml \\
        --out configs/gains/smc_px4_sih_quadx.yaml

Prints the grid (Mp %, Ts s per point) and the choice; ``--out`` rewrites the gain file with the new
a4, k7, k8 and a comment line saying where they came from; ``--profile-out`` writes the authority and the
lead into a copy of the vehicle profile (its other lines kept). Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np


def _usage(msg: str) -> None:
    print(f"tune_yaw_reference: {msg}", file=sys.stderr)
    raise SystemExit(2)


def yaw_flight(duration: float = 10.0, t_yaw: float = 4.0):
    """A hover at 5 m with a 90 deg yaw step (the step scenario's yaw, without the 20 m climb)."""
    from px4_smc.scenarios import RefTerm, load_scenario

    sc = load_scenario("step")
    return dataclasses.replace(sc, name="yaw_step", duration=duration, z=(RefTerm("step", 0.5, -5.0),), x=(), y=(),
                               yaw=(RefTerm("step", t_yaw, 90.0),))


def fly(airframe, loaded, cfg, a4: float, k7: float, sc, feedforward: bool = True,
        band: float = 0.02, profile=None) -> tuple[float | None, float | None, float | None]:
    """(Mp %, Ts s, excursion) of the yaw step with the yaw reference's a4, k7 (k8 from the equality);
    the excursion is the largest |error| after the response has first come within half the band, as a share
    of the band (a response that swings back to graze the band's edge settles late on a vehicle a little
    different). ``profile``: the node's vehicle profile (default the airframe's)."""
    from px4_smc.commands.simulate import airframe_controller
    from px4_smc.metrics import axis_metrics
    from px4_smc.simulate import simulate

    g = dataclasses.replace(loaded.gains, a4=float(a4), k7=float(k7))
    ctl, scale = airframe_controller("smc", dataclasses.replace(loaded, gains=g), cfg, airframe, outer_rate=100.0,
                                     yaw_feedforward=feedforward, profile=profile)
    res = simulate(sc, ctl, cfg, seed=0, airframe=airframe, thrust_scale=scale)
    if res.diverged:
        return None, None, None
    t0 = sc.yaw[0].t0
    y = np.degrees(np.unwrap(res.state[:, 8]))
    r = np.degrees(res.setpoint[:, 3])
    m = axis_metrics(res.t, y, r, t0, settling_band=band)
    after = res.t >= t0
    err = np.abs(y[after] - r[after]) / (band * abs(sc.yaw[0].value))
    inside = np.flatnonzero(err <= 0.5)
    excursion = float(err[inside[0]:].max()) if inside.size else None
    return m.get("overshoot_pct"), m.get("settling_time_s"), excursion


def _grid(spec) -> np.ndarray:
    lo, hi, n = spec
    return np.linspace(lo, hi, int(n))


def _write_profile(src: Path, out: Path, authority: float, lead: float, note: str) -> None:
    """``src`` with its ``yaw_authority`` / ``yaw_rate_lead_s`` lines replaced (appended when absent)."""
    keep = [ln for ln in src.read_text().splitlines()
            if not ln.startswith(("yaw_authority:", "yaw_rate_lead_s:")) and "tune_yaw_reference" not in ln]
    keep += [f"# {note}", f"yaw_authority: {authority:.3f}", f"yaw_rate_lead_s: {lead:.3f}"]
    out.write_text("\n".join(keep) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--airframe", required=True, help="jmavsim_iris | sih_quadx | an airframe file")
    ap.add_argument("--gains", default="tuned", help="the SMC gain file whose outer gains are kept")
    ap.add_argument("--a4", type=float, nargs=3, default=(1.0, 4.0, 7), metavar=("LO", "HI", "N"))
    ap.add_argument("--k7", type=float, nargs=3, default=(0.1, 1.2, 6), metavar=("LO", "HI", "N"))
    ap.add_argument("--authority", type=float, nargs=3, metavar=("LO", "HI", "N"),
                    help="the profile's yaw_authority over a grid (default: the profile's value)")
    ap.add_argument("--rate-lead", type=float, nargs=3, metavar=("LO", "HI", "N"),
                    help="the profile's yaw_rate_lead_s (s) over a grid (default: the profile's value)")
    ap.add_argument("--mp-max", type=float, default=2.0, help="largest overshoot accepted (%%, default 2)")
    ap.add_argument("--feedforward", action=argparse.BooleanOptionalAction, default=True,
                    help="the node sends the reference's yaw rate as PX4's feed-forward (fly's default)")
    ap.add_argument("--band", type=float, default=0.02, help="settling band (fraction; 0.05 for SIH's targets)")
    ap.add_argument("--margin", type=float, default=1.0,
                    help="largest |error| after the response has come within half the band, as a share of it (default 1: "
                         "any; on jMAVSim the pair reaching 0.93 of it on the fake went 1.0 on PX4 in 4 of 9 flights)")
    ap.add_argument("--out", help="write the gain file here (the --gains file with a4, k7, k8 replaced)")
    ap.add_argument("--profile-out", help="write the airframe's vehicle profile here with the chosen yaw_authority "
                                          "and yaw_rate_lead_s")
    args = ap.parse_args(argv)
    from px4_smc.commands.common import UserError, resolve_gains
    from px4_smc.config import load_config
    from px4_smc.control.smc import dependent_gains
    from px4_smc.model.px4_airframe import load_airframe
    from px4_smc.offboard.profile import PROFILE_DIR, profile_for_airframe

    for name in ("a4", "k7", "authority", "rate_lead"):
        spec = getattr(args, name)
        if spec is None:
            continue
        lo, hi, n = spec
        low = 1.0 if name == "authority" else (0.0 if name == "rate_lead" else 1e-12)
        if not (low <= lo <= hi and n >= 1 and float(n).is_integer()):
            _usage(f"--{name.replace('_', '-')}: expected {low:g} <= LO <= HI and an integer N >= 1")
    try:
        airframe = load_airframe(args.airframe)
        loaded = resolve_gains("smc", args.gains)
    except (UserError, ValueError, OSError) as exc:
        _usage(str(exc))
    profile = profile_for_airframe(airframe)
    if args.profile_out and not (PROFILE_DIR / f"{profile.name}.yaml").exists():
        _usage(f"--profile-out: airframe {airframe.name} has no shipped vehicle profile to copy "
               f"(configs/vehicles/{profile.name}.yaml)")
    authorities = _grid(args.authority) if args.authority else [profile.yaw_authority]
    leads = _grid(args.rate_lead) if args.rate_lead else [profile.yaw_rate_lead_s]
    cfg = load_config()
    sc = yaw_flight()
    rows = []
    for c in authorities:
        for lead in leads:
            prof = dataclasses.replace(profile, yaw_authority=float(c), yaw_rate_lead_s=float(lead))
            for a4 in _grid(args.a4):
                for k7 in _grid(args.k7):
                    mp, ts, exc = fly(airframe, loaded, cfg, a4, k7, sc, args.feedforward, args.band, prof)
                    rows.append((float(a4), float(k7), mp, ts, exc, float(c), float(lead)))
                    print(f"authority {c:4.2f} lead {lead:5.3f} s a4 {a4:5.2f} k7 {k7:5.2f}: Mp "
                          f"{mp if mp is None else round(mp, 2)} % Ts {ts if ts is None else round(ts, 3)} s, "
                          f"excursion {exc if exc is None else round(exc, 2)}", flush=True)
    ok = [r for r in rows if r[2] is not None and r[3] is not None and r[2] <= args.mp_max
          and r[4] is not None and r[4] <= args.margin]
    if not ok:
        print(f"no point overshoots at most {args.mp_max} % with an excursion of at most {args.margin}",
              file=sys.stderr)
        return 1
    best = min(ok, key=lambda r: r[3])
    base = fly(airframe, loaded, cfg, loaded.gains.a4, loaded.gains.k7, sc, args.feedforward, args.band, profile)
    print(f"gain file's a4 {loaded.gains.a4:.3f} k7 {loaded.gains.k7:.3f}, profile's authority "
          f"{profile.yaw_authority:g} lead {profile.yaw_rate_lead_s:g} s: Mp {base[0]} % Ts {base[1]} s, "
          f"excursion {base[2]}")
    print(f"chosen a4 {best[0]:.3f} k7 {best[1]:.3f} authority {best[5]:.3f} lead {best[6]:.3f} s: Mp {best[2]:.2f} % "
          f"Ts {best[3]:.3f} s, excursion {best[4]:.2f} (shortest Ts with Mp <= {args.mp_max} % and excursion <= "
          f"{args.margin}, {len(rows)} points, airframe {airframe.name})")
    how = f" with yaw_authority {best[5]:g}, yaw_rate_lead_s {best[6]:g}" if (best[5], best[6]) != (1.0, 0.0) else ""
    note = (f"yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on {airframe.name}" + how
            + f": Mp {best[2]:.2f} % Ts {best[3]:.3f} s on a 90 deg step in simulate --airframe, at most "
            f"{best[4]:.2f} of the band after coming within half of it")
    if args.out:
        import yaml

        src = Path(loaded.path) if loaded.path else None
        doc = yaml.safe_load(src.read_text()) if src is not None and src.exists() else {"controller": "smc",
                                                                                       "gains": {}}
        # k8 from the equality for the profile's vehicle, as the PX4 gain files hold it (build_yaw_reference
        # re-derives it for the reference's model, its Q_max times the authority)
        g = loaded.gains
        k8 = dependent_gains(g.a1, g.a2, g.a3, best[0], profile.vehicle)["k8"]
        doc.setdefault("gains", {}).update({"a4": best[0], "k7": best[1], "k8": float(k8)})
        doc["source"] = f"{doc.get('source', '')}; {note}".lstrip("; ")
        head = [ln for ln in src.read_text().splitlines() if ln.startswith("#")] if src is not None else []
        head = [ln for ln in head if "tune_yaw_reference" not in ln]
        Path(args.out).write_text("\n".join([*head, f"# {note}", ""]) + yaml.safe_dump(doc, sort_keys=False))
        print(f"wrote {args.out}")
    if args.profile_out:
        _write_profile(PROFILE_DIR / f"{profile.name}.yaml", Path(args.profile_out), best[5], best[6], note)
        print(f"wrote {args.profile_out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""One sample of a campaign: its draw, and its flights by every controller (common random numbers).

A sample is a pure function of (spec, index): each parameter draws from its own stream
``default_rng([seed, index, k])`` (k its place in :data:`~px4_smc.campaign.spec.PARAMETERS`), and the
flight seed (sensor noise, gusts) from ``SeedSequence([seed, index])``. Every controller flies the
same sample with the same seed, so controllers are compared on the same vehicles in the same wind.

A flight is the compiled rollout (:mod:`px4_smc.tuning.rollout`) for ``truth``, ``noisy`` and
``ekf-like``; for ``ekf`` the compiled rollout with the sensor chain and the EKF
(:mod:`px4_smc.tuning.ekf_rollout`, the flight of ``simulate(..., estimator="ekf")`` to the bit)
when numba is there, the structure is the paper's and the scenario is not scored on its
observers (``hold``), else :func:`px4_smc.simulate.simulate` itself; all are scored by
:func:`px4_smc.scoring.score_flight`, the code that scores ``simulate --json`` (the compiled
flights without the chattering measures, which need the law's commanded tilt).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..config import load_config
from ..gains import gain_path, load_gains, make_controller, px4_tuned_gains
from ..params import Config
from ..scenarios import load_scenario
from ..scoring import score_flight, step_axes, target_ratios
from .spec import PARAMETERS, CampaignSpec, ControllerEntry

__all__ = ["Sample", "draw_sample", "fly_sample", "sample_config", "tuning_flights", "ID_COLUMNS"]

#: The columns that name a flight (then the sample's parameters ``p_*``, then metrics ``AXIS_METRIC``).
ID_COLUMNS = ("sample", "seed", "scenario", "controller", "diverged", "targets_met")
_PAR_INDEX = {p.name: k for k, p in enumerate(PARAMETERS)}
_DROP = ("window_t0_s", "window_t1_s", "window_clipped")


@dataclass(frozen=True)
class Sample:
    """One draw: the sample's index, its flight seed and each parameter's value."""

    index: int
    seed: int
    values: tuple[tuple[str, float], ...]

    def get(self, name: str, default: float) -> float:
        return dict(self.values).get(name, default)


def draw_sample(spec: CampaignSpec, index: int) -> Sample:
    """Sample ``index`` of ``spec`` (independent of every other sample and of the order they are flown)."""
    values = tuple((name, d.draw(np.random.default_rng([spec.seed, index, _PAR_INDEX[name]])))
                   for name, d in spec.parameters)
    seed = int(np.random.SeedSequence([spec.seed, index]).generate_state(1)[0])
    return Sample(index, seed, values)


@functools.lru_cache(maxsize=4)
def _context(spec: CampaignSpec) -> tuple[Config, dict, dict, Any]:
    """What every flight of a spec shares in one process: the config, scenarios, gains, airframe."""
    from ..model.px4_airframe import load_airframe

    cfg = load_config()
    scenarios = {s: load_scenario(s) for s in spec.scenarios}
    airframe = load_airframe(spec.airframe) if spec.airframe else None
    gains = {}
    for e in spec.controllers:
        which = px4_tuned_gains(e.controller, e.gains, airframe.name if airframe is not None else None)
        path = gain_path(e.controller, which)
        if which == "tuned" and not path.exists():
            path = gain_path(e.controller, "paper")
        gains[e.label] = load_gains(path, e.controller)
    return cfg, scenarios, gains, airframe


def sample_config(cfg: Config, spec: CampaignSpec, sample: Sample, nominal_vehicle: Any) -> Config:
    """``cfg`` with the sample's plant (``plant.*`` scales of ``nominal_vehicle``), wind and sensors."""
    v = nominal_vehicle
    s = sample.get
    over = {}
    for name, fields_ in (("mass", ("mass",)), ("inertia", ("Jx", "Jy", "Jz")), ("thrust", ("T_max",)),
                          ("torque", ("Q_max",)), ("drag", ("K1", "K2")), ("arm_length", ("arm_length",))):
        k = s(name, 1.0)
        if k != 1.0:
            over.update({f: getattr(v, f) * k for f in fields_})
    if over:
        cfg = replace(cfg, plant_overrides=tuple(sorted(over.items())))
    speed, direction, gust = s("wind_speed", 0.0), math.radians(s("wind_direction", 0.0)), s("gust", 0.0)
    if speed or gust:
        w = cfg.wind
        cfg = replace(cfg, wind=replace(w, north=w.north + speed * math.cos(direction),
                                        east=w.east + speed * math.sin(direction),
                                        north_dev=math.hypot(w.north_dev, gust), east_dev=math.hypot(w.east_dev, gust)))
    if spec.estimator == "ekf":
        sn = cfg.sensors
        k = s("noise", 1.0)
        sn = replace(sn, accel_noise=sn.accel_noise * k, gyro_noise=sn.gyro_noise * k, mag_noise=sn.mag_noise * k,
                     baro_noise=sn.baro_noise * k, gps_pos_noise=sn.gps_pos_noise * k,
                     gps_vel_noise=sn.gps_vel_noise * k, gps_delay=s("gps_delay", sn.gps_delay))
        cfg = replace(cfg, sensors=sn)
    return cfg


def _flat(scored: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for ax, m in scored["axes"].items():
        for k, v in m.items():
            if k not in _DROP:
                out[f"{ax}_{k}"] = v
    for k, v in scored["extras"].items():
        if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "duration_s":
            out[k] = v
    return out


def meets_targets(spec: CampaignSpec, scored: dict[str, Any], diverged: bool) -> bool | None:
    """All of the spec's targets met on this flight (None: the scenario has none of the target axes)."""
    ratios = target_ratios(scored["axes"], spec.targets)
    if not ratios:
        return None
    return not diverged and all(r <= 1.0 for _, _, r in ratios)


def fly_sample(spec: CampaignSpec, index: int, scenario: str, labels: tuple[str, ...] | None = None,
               ) -> list[dict[str, Any]]:
    """Fly sample ``index`` of ``scenario`` with each controller of ``labels`` (default all): one row each."""
    from ..tuning import rollout

    cfg0, scenarios, gains, airframe = _context(spec)
    sc = scenarios[scenario]
    sample = draw_sample(spec, index)
    nominal = airframe.vehicle if airframe is not None else cfg0.vehicle
    cfg = sample_config(cfg0, spec, sample, nominal)
    entries = [e for e in spec.controllers if labels is None or e.label in labels]
    rows = []
    prep = None
    ekf = spec.estimator == "ekf"
    # ekf: the compiled rollout with the sensors and the EKF (the same flight as simulate's) where it
    # applies: numba, the paper's structure, a scenario scored without the observers' outputs
    fast_ekf = ekf and airframe is None and rollout.numba_available() and sc.metrics != "hold"
    if not ekf or fast_ekf:
        prep = rollout.prepare_flight(sc, cfg, spec.duration, outer_delay=0.0 if ekf else sample.get("link_delay", 0.0),
                                      airframe=airframe, outer_rate=spec.outer_rate, seed=sample.seed)
    for e in entries:
        loaded = gains[e.label]
        if not ekf:
            scored, diverged = _fly_rollout(rollout, prep, e, loaded, spec, sample, sc)
        elif fast_ekf and e.controller in rollout.CONTROLLER_KERNELS:
            scored, diverged = _fly_fast_ekf(prep, e, loaded, cfg, spec, sample, sc)
        else:
            scored, diverged = _fly_ekf(e, loaded, cfg, spec, sample, sc)
        row = {"sample": index, "seed": sample.seed, "scenario": scenario, "controller": e.label,
               "diverged": bool(diverged), "targets_met": meets_targets(spec, scored, diverged)}
        row.update({f"p_{n}": v for n, v in sample.values})
        end = spec.duration if spec.duration is not None else sc.duration
        late = [ax for ax, t0 in step_axes(sc).items() if t0 >= end]  # a step the record ends before
        row.update(_flat({**scored, "axes": {ax: m for ax, m in scored["axes"].items() if ax not in late}}))
        rows.append(row)
    return rows


def _fly_rollout(rollout, prep, e: ControllerEntry, loaded, spec: CampaignSpec, sample: Sample, sc):
    gk = loaded.gains
    if prep.px4 is not None:  # the outer SMC built for the node's profile of the airframe
        from ..offboard.profile import smc_gains_for

        gk = smc_gains_for(loaded.gains, prep.px4.profile.vehicle)
    noise = None
    if spec.estimator in ("noisy", "ekf-like"):
        base = rollout.NoiseSpec() if spec.estimator == "noisy" else rollout.NoiseSpec.ekf_like()
        noise = base.scaled(sample.get("noise", 1.0))
    r = rollout.fly(prep, e.controller, gk, noise, sample.seed)
    scored = score_flight(sc, r.t, r.state[:, 0:3], r.state[:, 8], r.setpoint, controller=e.label,
                          seed=sample.seed, diverged=r.diverged, settling_band=spec.settling_band)
    return scored, r.diverged


def _fly_fast_ekf(prep, e: ControllerEntry, loaded, cfg: Config, spec: CampaignSpec, sample: Sample, sc):
    """:func:`_fly_ekf`'s flight on the compiled rollout (scored as the other compiled flights:
    the law's commanded tilt is not recorded, so no chattering measures)."""
    from ..tuning.ekf_rollout import fly_ekf

    r = fly_ekf(prep, e.controller, loaded.gains, cfg, sample.seed)
    scored = score_flight(sc, r.t, r.state[:, 0:3], r.state[:, 8], r.setpoint, controller=e.label,
                          seed=sample.seed, diverged=r.diverged, settling_band=spec.settling_band)
    return scored, r.diverged


def _fly_ekf(e: ControllerEntry, loaded, cfg: Config, spec: CampaignSpec, sample: Sample, sc):
    from ..simulate import simulate

    ctl = make_controller(loaded, cfg)  # the law's model: the nominal vehicle (cfg.vehicle)
    res = simulate(sc, ctl, cfg, estimator="ekf", seed=sample.seed, duration=spec.duration)
    scored = score_flight(sc, res.t, res.state[:, 0:3], res.state[:, 8], res.setpoint, controller=e.label,
                          seed=sample.seed, observers=res.outputs, force_dist=res.force_dist,
                          torque_dist=res.torque_dist, diverged=res.diverged, tilt_cmd=res.target[:, :2],
                          tau=res.tau, tilt_limit_deg=getattr(loaded.gains, "tilt_max_deg", None),
                          settling_band=spec.settling_band)
    return scored, res.diverged


def tuning_flights(spec: CampaignSpec, samples: int, seed: int) -> tuple[tuple[Any, float], ...]:
    """Prepared rollout flights of ``samples`` plants of ``spec`` for ``px4-smc tune --plants``.

    The samples are drawn with ``seed`` in place of the spec's, so a tuning never sees the plants
    the campaign then judges it on; every scenario of the spec on every sample, (prep, duration)
    as :class:`px4_smc.tuning.executor.FlightJob` takes them. Neither the spec's estimator nor the
    sample's ``noise`` scale is used: a tuning flies the compiled rollout with one NoiseSpec (``tune
    --noise``) for every flight; the plants are the same draws whatever the estimator.
    """
    from ..tuning import rollout

    tspec = replace(spec, seed=seed, samples=samples)
    cfg0, scenarios, _, airframe = _context(tspec)
    nominal = airframe.vehicle if airframe is not None else cfg0.vehicle
    out = []
    for i in range(samples):
        sample = draw_sample(tspec, i)
        cfg = sample_config(cfg0, tspec, sample, nominal)
        for name, sc in scenarios.items():
            dur = spec.duration if spec.duration is not None else sc.duration
            out.append((rollout.prepare_flight(sc, cfg, dur, outer_delay=sample.get("link_delay", 0.0),
                                               airframe=airframe, outer_rate=spec.outer_rate, seed=sample.seed),
                        dur))
    return tuple(out)

"""A campaign spec (``configs/campaigns/*.yaml``): what is flown, by whom, over which distributions.

::

    name: robustness
    samples: 500            # vehicles / conditions drawn
    seed: 1                 # everything random follows from it
    scenarios: [step]
    controllers: [smc, pid-position, {controller: pid-rate, gains: paper}]
    estimator: ekf-like     # truth | noisy | ekf-like | ekf
    airframe: sih_quadx     # optional: PX4's inner loop on a PX4 airframe (smc only)
    parameters:             # one distribution per sampled quantity (see PARAMETERS)
      mass: {uniform: [0.75, 1.25]}
      wind_speed: {uniform: [0.0, 10.0]}
      noise: 2.0            # a plain number: fixed
    targets:                # per axis, on the scenarios with step metrics
      x: {overshoot_pct: 4.5, settling_time_s: 2.4}
    settling_band: 0.02     # Ts band, share of the step

Every error is a :class:`~px4_smc.config.ConfigError`: one line naming the file and key.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..config import CONFIG_DIR, ConfigError, read_yaml, shipped_or_path
from ..gains import controllers as known_controllers
from ..scoring import parse_targets

__all__ = ["CAMPAIGN_DIR", "PARAMETERS", "ESTIMATORS", "Parameter", "Distribution", "ControllerEntry",
           "CampaignSpec", "load_spec", "spec_from_mapping", "list_specs"]

CAMPAIGN_DIR = CONFIG_DIR / "campaigns"

#: The state the controller sees, in the compiled rollout (~1000x real time): the true state
#: (``truth``), plus the rollout's white noise (``noisy``: ``NoiseSpec()`` times ``noise``), or plus
#: Gauss-Markov noise with the std and correlation times measured on this project's EKF
#: (``ekf-like``: ``NoiseSpec.ekf_like()`` times ``noise``); or the full Table 1 sensor chain and EKF
#: of ``simulate --estimator ekf`` (``ekf``, Python, ~6x real time per core here).
ESTIMATORS = ("truth", "noisy", "ekf-like", "ekf")


@dataclass(frozen=True)
class Parameter:
    """A quantity a campaign can sample."""

    name: str
    unit: str
    low: float  # support: low <= value (<= high)
    high: float
    doc: str
    needs: tuple[str, ...] = ()  # estimators it applies to (empty: every one)


#: The sampled quantities, in a fixed order (each draws from its own random stream, so adding a
#: parameter to a spec does not change the others' samples). Scales multiply the nominal vehicle
#: (Table 5, or the PX4 airframe's); the law keeps its model of the nominal vehicle.
PARAMETERS: tuple[Parameter, ...] = (
    Parameter("mass", "x nominal", 1e-3, math.inf, "plant mass scale"),
    Parameter("inertia", "x nominal", 1e-3, math.inf, "plant Jx, Jy, Jz scale"),
    Parameter("thrust", "x nominal", 1e-3, math.inf, "rotor thrust constant scale (T_max)"),
    Parameter("torque", "x nominal", 1e-3, math.inf, "rotor torque constant scale (Q_max)"),
    Parameter("drag", "x nominal", 0.0, math.inf, "drag scale (K1 and K2)"),
    Parameter("arm_length", "x nominal", 1e-3, math.inf, "arm length scale"),
    Parameter("wind_speed", "m/s", 0.0, 50.0, "steady horizontal wind"),
    Parameter("wind_direction", "deg", -360.0, 720.0, "where the steady wind blows to, from north, clockwise"),
    Parameter("gust", "m/s", 0.0, 20.0, "Table 3 N-DEV and E-DEV (Gauss-Markov gust std per axis)"),
    Parameter("noise", "x Table 1", 0.0, 100.0, "sensor noise scale", ("noisy", "ekf-like", "ekf")),
    Parameter("gps_delay", "s", 0.0, 2.0, "GPS_D, Table 1 (the EKF's fusion horizon follows it)", ("ekf",)),
    Parameter("link_delay", "s", 0.0, 1.0, "round trip the outer law sees the vehicle late by",
              ("truth", "noisy", "ekf-like")),
)
_BY_NAME = {p.name: p for p in PARAMETERS}

_DISTS = ("uniform", "normal", "lognormal", "choice")


@dataclass(frozen=True)
class Distribution:
    """``uniform [low, high]``, ``normal [mean, std]``, ``lognormal [median, sigma]`` (of the log),
    ``choice [v1, v2, ...]`` (equally likely) or ``fixed [value]``."""

    kind: str
    args: tuple[float, ...]

    @property
    def varies(self) -> bool:
        return self.kind != "fixed" and not (self.kind == "choice" and len(set(self.args)) == 1)

    def support(self) -> tuple[float, float]:
        """Where the values fall (normal: mean +- 5 std, the range a spec is checked against)."""
        a = self.args
        if self.kind == "uniform":
            return a[0], a[1]
        if self.kind == "normal":
            return a[0] - 5.0 * a[1], a[0] + 5.0 * a[1]
        if self.kind == "lognormal":
            return a[0] * math.exp(-5.0 * a[1]), a[0] * math.exp(5.0 * a[1])
        return min(a), max(a)

    def draw(self, rng) -> float:
        """One value from ``rng`` (a numpy Generator)."""
        a = self.args
        if self.kind == "fixed":
            return a[0]
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "normal":
            return float(rng.normal(a[0], a[1]))
        if self.kind == "lognormal":
            return float(a[0] * math.exp(a[1] * rng.standard_normal()))
        return float(a[int(rng.integers(len(a)))])

    def describe(self) -> str:
        if self.kind == "fixed":
            return f"{self.args[0]:g}"
        return f"{self.kind} [{', '.join(f'{v:g}' for v in self.args)}]"


@dataclass(frozen=True)
class ControllerEntry:
    """One controller of a campaign, with the gain set it flies (``tuned``, ``paper`` or a file)."""

    controller: str
    gains: str = "tuned"

    @property
    def label(self) -> str:
        return self.controller if self.gains == "tuned" else f"{self.controller}:{Path(self.gains).stem}"


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign (see the module docstring)."""

    name: str
    samples: int
    seed: int
    scenarios: tuple[str, ...]
    controllers: tuple[ControllerEntry, ...]
    estimator: str = "ekf-like"
    parameters: tuple[tuple[str, Distribution], ...] = ()
    targets: tuple[tuple[str, tuple[tuple[str, float], ...]], ...] = ()
    airframe: str | None = None
    outer_rate: float = 100.0
    duration: float | None = None
    settling_band: float = 0.02
    description: str = ""
    source: str = field(default="", compare=False)

    def distribution(self, name: str) -> Distribution | None:
        return dict(self.parameters).get(name)

    @property
    def varied(self) -> tuple[str, ...]:
        """The parameters that differ between samples."""
        return tuple(n for n, d in self.parameters if d.varies)

    def to_json(self) -> dict[str, Any]:
        """A plain form (what a resumed campaign is compared against)."""
        return {
            "name": self.name, "samples": self.samples, "seed": self.seed, "scenarios": list(self.scenarios),
            "controllers": [{"controller": c.controller, "gains": c.gains} for c in self.controllers],
            "estimator": self.estimator,
            "parameters": {n: d.args[0] if d.kind == "fixed" else {d.kind: list(d.args)} for n, d in self.parameters},
            "targets": {ax: dict(m) for ax, m in self.targets},
            "airframe": self.airframe, "outer_rate": self.outer_rate, "duration": self.duration,
            "settling_band": self.settling_band,
        }


def list_specs() -> list[str]:
    """Names of the shipped specs."""
    return sorted(p.stem for p in CAMPAIGN_DIR.glob("*.yaml"))


def load_spec(name_or_path: str | os.PathLike[str], samples: int | None = None) -> CampaignSpec:
    """Load a shipped spec by name (``robustness``) or a YAML path; ``samples`` overrides its count."""
    p = shipped_or_path(name_or_path, CAMPAIGN_DIR, "campaign")
    return spec_from_mapping(read_yaml(p), str(p), samples)


def _number(v: Any, f: str, key: str, *, integer: bool = False) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or (integer and float(v) != int(v)):
        raise ConfigError(f, key, "an integer" if integer else "a finite number", v)
    return int(v) if integer else float(v)


def _distribution(v: Any, f: str, key: str, par: Parameter) -> Distribution:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        d = Distribution("fixed", (_number(v, f, key),))
    else:
        if not (isinstance(v, Mapping) and len(v) == 1 and next(iter(v)) in _DISTS):
            raise ConfigError(f, key, "a number or one of {uniform: [low, high]}, {normal: [mean, std]}, "
                              "{lognormal: [median, sigma]}, {choice: [v1, ...]}", v)
        kind, args = next(iter(v.items()))
        if not isinstance(args, (list, tuple)) or not args:
            raise ConfigError(f, f"{key}.{kind}", "a list of numbers", args)
        vals = tuple(_number(a, f, f"{key}.{kind}") for a in args)
        if kind != "choice" and len(vals) != 2:
            raise ConfigError(f, f"{key}.{kind}", "two numbers", args)
        if kind == "uniform" and not vals[0] <= vals[1]:
            raise ConfigError(f, f"{key}.uniform", "low <= high", args)
        if kind == "normal" and not vals[1] >= 0:
            raise ConfigError(f, f"{key}.normal", "a std >= 0", args)
        if kind == "lognormal" and not (vals[0] > 0 and vals[1] >= 0):
            raise ConfigError(f, f"{key}.lognormal", "a median > 0 and a sigma >= 0", args)
        d = Distribution(kind, vals)
    lo, hi = d.support()
    if lo < par.low or hi > par.high:
        where = "" if d.kind != "normal" else " (a normal is checked over mean +- 5 std)"
        raise ConfigError(f, key, f"values within [{par.low:g}, {par.high:g}] {par.unit}{where}", v)
    return d


def spec_from_mapping(data: Any, f: str = "<spec>", samples: int | None = None) -> CampaignSpec:
    """Validate a parsed spec (see the module docstring); ``f`` names it in errors."""
    from ..model.px4_airframe import load_airframe
    from ..scenarios import load_scenario

    if not isinstance(data, Mapping):
        raise ConfigError(f, "", "a mapping of campaign keys", data)
    known = ("name", "description", "samples", "seed", "scenarios", "controllers", "estimator", "parameters",
             "targets", "airframe", "outer_rate", "duration", "settling_band")
    for k in data:
        if k not in known:
            raise ConfigError(f, str(k), "a campaign key (one of: " + ", ".join(known) + ")")
    name = data.get("name", Path(f).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f, "name", "a non-empty string", name)
    n = samples if samples is not None else data.get("samples")
    if n is None:
        raise ConfigError(f, "samples", "a number of samples >= 1 (or --samples N)")
    n = _number(n, f, "samples", integer=True)
    if n < 1:
        raise ConfigError(f, "samples", "a number of samples >= 1", n)
    seed = _number(data.get("seed", 0), f, "seed", integer=True)
    if seed < 0:
        raise ConfigError(f, "seed", "an integer >= 0", seed)
    scs = data.get("scenarios", ["step"])
    if isinstance(scs, str):
        scs = [scs]
    if not isinstance(scs, list) or not scs or not all(isinstance(s, str) for s in scs):
        raise ConfigError(f, "scenarios", "a list of scenario names or YAML paths", scs)
    for i, s in enumerate(scs):
        try:
            load_scenario(s)
        except ConfigError as exc:
            raise ConfigError(f, f"scenarios[{i}]", f"a scenario ({exc})", s) from None
    if len(set(scs)) != len(scs):
        raise ConfigError(f, "scenarios", "each scenario once", scs)
    ctls = data.get("controllers")
    if not isinstance(ctls, list) or not ctls:
        raise ConfigError(f, "controllers", "a list of controllers (names or {controller, gains})", ctls)
    entries = []
    for i, c in enumerate(ctls):
        if isinstance(c, str):
            c = {"controller": c}
        if not isinstance(c, Mapping) or set(c) - {"controller", "gains"} or "controller" not in c:
            raise ConfigError(f, f"controllers[{i}]", "a controller name or {controller: NAME, gains: SET}", c)
        if c["controller"] not in known_controllers():
            raise ConfigError(f, f"controllers[{i}].controller", "one of " + ", ".join(known_controllers()),
                              c["controller"])
        gains = c.get("gains", "tuned")
        if not isinstance(gains, str) or not gains:
            raise ConfigError(f, f"controllers[{i}].gains", "tuned, paper or a gain file", gains)
        entries.append(ControllerEntry(c["controller"], gains))
    if len({e.label for e in entries}) != len(entries):
        raise ConfigError(f, "controllers", "each controller and gain set once", ctls)
    est = data.get("estimator", "ekf-like")
    if est not in ESTIMATORS:
        raise ConfigError(f, "estimator", "one of " + ", ".join(ESTIMATORS), est)
    airframe = data.get("airframe")
    if airframe is not None:
        if not isinstance(airframe, str):
            raise ConfigError(f, "airframe", "a PX4 airframe name (configs/px4_airframes) or file", airframe)
        load_airframe(airframe)
        if est == "ekf":
            raise ConfigError(f, "airframe", "estimator truth, noisy or ekf-like (the compiled PX4 loop)", est)
        from ..tuning.rollout import PX4_OUTER_LAWS  # the laws the compiled PX4 loop steps

        bad = [e.label for e in entries if e.controller not in PX4_OUTER_LAWS]
        if bad:
            raise ConfigError(f, "controllers", f"{' or '.join(PX4_OUTER_LAWS)} only with an airframe (PX4's "
                              "inner loop flies their outer law)", bad)
    outer_rate = _number(data.get("outer_rate", 100.0), f, "outer_rate")
    if not outer_rate > 0:
        raise ConfigError(f, "outer_rate", "a rate > 0 (Hz)", outer_rate)
    duration = data.get("duration")
    if duration is not None:
        duration = _number(duration, f, "duration")
        if not 0 < duration <= 3600:
            raise ConfigError(f, "duration", "0 < s <= 3600", duration)
    band = _number(data.get("settling_band", 0.02), f, "settling_band")
    if not 0 < band < 1:
        raise ConfigError(f, "settling_band", "a share of the step in (0, 1), e.g. 0.02", band)
    pars = data.get("parameters") or {}
    if not isinstance(pars, Mapping):
        raise ConfigError(f, "parameters", "a mapping of parameter: distribution", pars)
    dists = []
    for k, v in pars.items():
        par = _BY_NAME.get(k)
        if par is None:
            raise ConfigError(f, f"parameters.{k}", "a parameter (one of: " + ", ".join(_BY_NAME) + ")")
        if par.needs and est not in par.needs:
            raise ConfigError(f, f"parameters.{k}", "estimator " + " or ".join(par.needs) + " (it has no effect "
                              f"with {est})", est)
        if k == "link_delay" and est == "ekf":
            raise ConfigError(f, f"parameters.{k}", "estimator truth, noisy or ekf-like", est)
        dists.append((k, _distribution(v, f, f"parameters.{k}", par)))
    dists.sort(key=lambda kv: [p.name for p in PARAMETERS].index(kv[0]))
    targets = parse_targets(data.get("targets"), f)
    return CampaignSpec(name=name, samples=n, seed=seed, scenarios=tuple(scs), controllers=tuple(entries),
                        estimator=est, parameters=tuple(dists), targets=targets, airframe=airframe,
                        outer_rate=outer_rate, duration=duration, settling_band=band,
                        description=str(data.get("description", "")), source=f)

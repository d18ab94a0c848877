"""Search spaces (``configs/tuning/<controller>.yaml``): which gains the PSO moves, and within which bounds.

A particle is a point in the space of the *free* gains. :meth:`SearchSpace.gains`
turns it into the controller's gains: for the SMC the dependent gains of
section 2.2 are derived with :func:`px4_smc.control.smc.dependent_gains`, so
every particle satisfies the stability conditions by construction.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..config import CONFIG_DIR, ConfigError, read_yaml
from ..control.smc import dependent_gains
from ..gains import gain_class
from ..model.px4_airframe import load_airframe
from ..params import VehicleParams
from ..scoring import parse_targets
from .score import WEIGHTINGS

__all__ = ["SearchSpace", "load_space", "space_path", "TUNING_DIR", "DEPENDENT"]

TUNING_DIR = CONFIG_DIR / "tuning"

#: Gains fixed by the equality conditions of section 2.2; never free.
DEPENDENT = {"smc": ("k2", "k4", "k6", "k8"), "asmc": ("k2", "k4", "k6", "k8")}


def _gain_class(controller: str) -> type:
    return gain_class(controller)


@dataclass(frozen=True)
class SearchSpace:
    """Free gains with bounds, fixed gains, and the tuning flight."""

    controller: str
    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    fixed: dict[str, float]
    scenario: str
    duration: float | None
    path: str
    weighting: str = "literal"
    #: (scenario, duration or None) of every flight a particle flies; its score is the sum of their
    #: eq. (45) scores. ``scenario`` / ``duration`` above are the first flight's.
    flights: tuple[tuple[str, float | None], ...] = ()
    #: Particle 0 of the initial swarm (free-gain vector), or None: all uniform in the bounds.
    start: np.ndarray | None = None
    #: Per flight: the round trip (s) by which the outer law sees the vehicle late (a MAVLink link's);
    #: empty = all 0, the paper's in-process loop.
    delays: tuple[float, ...] = ()
    #: A PX4 airframe (name or file): every flight flies it with PX4's inner loop and the outer law at
    #: ``outer_rate`` Hz, as ``simulate --airframe`` (None: the paper's plant and the controller's own loop).
    airframe: str | None = None
    outer_rate: float = 100.0
    #: ``score: targets``: the limits a flight is scored against (:func:`px4_smc.tuning.score.targets_score`).
    targets: tuple = ()
    #: The settling time's band (share of the step) for Ts, in eq. (45) and the targets alike.
    settling_band: float = 0.02

    def __post_init__(self) -> None:
        if not self.flights:
            object.__setattr__(self, "flights", ((self.scenario, self.duration),))
        if len(self.delays) != len(self.flights):
            object.__setattr__(self, "delays", (0.0,) * len(self.flights))

    @property
    def dim(self) -> int:
        return len(self.names)

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(x, self.low), self.high)

    def values(self, x: np.ndarray, vehicle: VehicleParams) -> dict[str, float]:
        """Every gain of the controller for particle ``x`` (free + fixed + derived)."""
        vals = dict(self.fixed)
        vals.update({n: float(v) for n, v in zip(self.names, x)})
        if self.controller in DEPENDENT:
            vals.update(dependent_gains(vals["a1"], vals["a2"], vals["a3"], vals["a4"], vehicle))
        return vals

    def gains(self, x: np.ndarray, vehicle: VehicleParams) -> Any:
        """The gains dataclass of particle ``x``."""
        cls = _gain_class(self.controller)
        return cls(**self.values(x, vehicle))


def space_path(controller: str) -> Path:
    return TUNING_DIR / f"{controller.replace('-', '_')}.yaml"


def load_space(path: str | os.PathLike[str]) -> SearchSpace:
    """Load and validate a search-space file; every error is a one-line :class:`ConfigError`."""
    f = str(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f, "", "a mapping with keys controller, bounds", data)
    known = ("controller", "scenario", "duration", "flights", "score", "fixed", "bounds", "start", "airframe",
             "outer_rate", "targets", "settling_band")
    for k in data:
        if k not in known:
            raise ConfigError(f, str(k), "a known key (one of: " + ", ".join(known) + ")", "unknown key")
    from .rollout import CONTROLLER_KERNELS  # tunable = has a scalar kernel for the compiled rollout

    controller = data.get("controller")
    if not isinstance(controller, str) or controller not in CONTROLLER_KERNELS:
        raise ConfigError(f, "controller", "one of " + ", ".join(CONTROLLER_KERNELS), controller)
    cls = _gain_class(controller)
    gain_fields = {fl.name: fl for fl in fields(cls)}
    numeric = {n for n, fl in gain_fields.items() if fl.type in (float, "float")}

    bounds = data.get("bounds")
    if not isinstance(bounds, dict) or not bounds:
        raise ConfigError(f, "bounds", "a non-empty mapping gain: [low, high]", bounds)
    names, lo, hi = [], [], []
    dependent = DEPENDENT.get(controller, ())
    for name, b in bounds.items():
        key = f"bounds.{name}"
        if name in dependent:
            raise ConfigError(f, key, "a free gain; it is derived from the stability conditions of section 2.2",
                              name)
        if name not in numeric:
            raise ConfigError(f, key, f"a numeric gain of {controller} (one of: {', '.join(sorted(numeric))})",
                              name)
        if (not isinstance(b, (list, tuple)) or len(b) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in b)):
            raise ConfigError(f, key, "[low, high] with two numbers", b)
        a, c = float(b[0]), float(b[1])
        if not (np.isfinite(a) and np.isfinite(c) and a < c):
            raise ConfigError(f, key, "finite low < high", b)
        names.append(str(name))
        lo.append(a)
        hi.append(c)

    fixed_raw = data.get("fixed", {}) or {}
    if not isinstance(fixed_raw, dict):
        raise ConfigError(f, "fixed", "a mapping gain: value", fixed_raw)
    fixed: dict[str, float] = {}
    for name, v in fixed_raw.items():
        if name not in gain_fields or name in dependent or name in names:
            raise ConfigError(f, f"fixed.{name}", "a gain that is neither free nor derived", name)
        fixed[str(name)] = v

    def _duration(key: str, duration: Any) -> float | None:
        if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                     or not np.isfinite(duration) or not duration > 0):
            raise ConfigError(f, key, "a positive number of seconds", duration)
        return None if duration is None else float(duration)

    flights: list[tuple[str, float | None]] = []
    delays: list[float] = []
    if "flights" in data:
        if "scenario" in data or "duration" in data:
            raise ConfigError(f, "flights", "either flights or scenario/duration, not both", "both given")
        fl = data["flights"]
        if not isinstance(fl, list) or not fl:
            raise ConfigError(f, "flights", "a non-empty list of {scenario: NAME, duration: S}", fl)
        for i, item in enumerate(fl):
            if not isinstance(item, dict) or not set(item) <= {"scenario", "duration", "delay"} \
                    or not isinstance(item.get("scenario"), str):
                raise ConfigError(f, f"flights[{i}]", "a mapping {scenario: NAME, duration: S, delay: S}", item)
            flights.append((item["scenario"], _duration(f"flights[{i}].duration", item.get("duration"))))
            d = item.get("delay", 0.0)
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not (np.isfinite(d) and 0 <= d <= 1):
                raise ConfigError(f, f"flights[{i}].delay", "a round trip in seconds, 0 <= s <= 1", d)
            delays.append(float(d))
        scenario, duration = flights[0]
    else:
        scenario = data.get("scenario", "tuning")
        if not isinstance(scenario, str):
            raise ConfigError(f, "scenario", "a scenario name or path", scenario)
        duration = _duration("duration", data.get("duration"))
        flights.append((scenario, duration))
    weighting = data.get("score", "literal")
    if weighting not in WEIGHTINGS:
        raise ConfigError(f, "score", "literal or normalized (how eq. 45 weights the criteria), or targets",
                          weighting)
    targets = parse_targets(data.get("targets"), f)
    if weighting == "targets" and not targets:
        raise ConfigError(f, "targets", "the limits to score against with score: targets "
                          "({x: {overshoot_pct: %, settling_time_s: s}, ...})", data.get("targets"))
    if targets and weighting != "targets":
        raise ConfigError(f, "score", "targets (the file gives targets)", weighting)
    band = data.get("settling_band", 0.02)
    if isinstance(band, bool) or not isinstance(band, (int, float)) or not 0 < band < 1:
        raise ConfigError(f, "settling_band", "a share of the step in (0, 1), e.g. 0.02", band)
    start = None
    if data.get("start") is not None:
        st = data["start"]
        if not isinstance(st, dict) or set(st) != set(names) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in st.values()):
            raise ConfigError(f, "start", "a mapping of every free gain (the keys of bounds) to a number", st)
        start = np.array([float(st[n]) for n in names])
        for n, v, a, c in zip(names, start, lo, hi):
            if not a <= v <= c:
                raise ConfigError(f, f"start.{n}", f"a value inside its bounds [{a:g}, {c:g}]", v)
    airframe = data.get("airframe")
    outer_rate = data.get("outer_rate", 100.0)
    if airframe is not None:
        if not isinstance(airframe, str):
            raise ConfigError(f, "airframe", "a PX4 airframe name (configs/px4_airframes) or file", airframe)
        from .rollout import PX4_OUTER_LAWS  # the laws the compiled PX4 loop steps

        if controller not in PX4_OUTER_LAWS:
            raise ConfigError(f, "airframe", f"controller {' or '.join(PX4_OUTER_LAWS)} (PX4's inner loop flies "
                              "their outer law)", controller)
        load_airframe(airframe)  # a bad airframe is a one-line ConfigError now, not in the first flight
    if isinstance(outer_rate, bool) or not isinstance(outer_rate, (int, float)) or not (
            np.isfinite(outer_rate) and outer_rate > 0):
        raise ConfigError(f, "outer_rate", "a rate > 0 (Hz)", outer_rate)
    space = SearchSpace(controller, tuple(names), np.array(lo), np.array(hi), fixed, scenario,
                        duration, f, weighting, tuple(flights), start, tuple(delays), airframe, float(outer_rate),
                        targets, float(band))
    # the bounds must respect each gain's own limits (e.g. c_x > 0 of section 2.2)
    for name, a, c in zip(names, lo, hi):
        meta = gain_fields[name].metadata
        if meta.get("gt") is not None and not a > meta["gt"]:
            raise ConfigError(f, f"bounds.{name}", f"a low bound > {meta['gt']:g}", a)
        if meta.get("ge") is not None and not a >= meta["ge"]:
            raise ConfigError(f, f"bounds.{name}", f"a low bound >= {meta['ge']:g}", a)
        if meta.get("le") is not None and not c <= meta["le"]:
            raise ConfigError(f, f"bounds.{name}", f"a high bound <= {meta['le']:g}", c)
    from dataclasses import MISSING

    required = {n for n, fl in gain_fields.items() if fl.default is MISSING and fl.default_factory is MISSING}
    missing = sorted(required - set(names) - set(fixed) - set(dependent))
    if missing:
        raise ConfigError(f, "bounds", "every gain either free (bounds) or fixed; missing: " + ", ".join(missing))
    return space

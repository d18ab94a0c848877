"""Gain files (``configs/gains/*.yaml``) -> controllers.

A gain file names its controller and holds its gains::

    controller: smc          # smc | pid-position | pid-rate | asmc
    source: "paper, Table 7"
    gains: {a1: 3.5524, ...}

``--gains paper``, ``--gains tuned`` and ``--gains robust`` name the shipped files
``configs/gains/<controller>_<paper|tuned|robust>.yaml``; anything else is a path (``robust``: tuned
against the robustness campaign's targets on sampled plants, docs/campaigns.md).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .config import CONFIG_DIR, ConfigError, build, read_yaml
from .control.smc import check_stability
from .params import Config

__all__ = ["GAIN_DIR", "LoadedGains", "CONTROLLERS", "controllers", "load_gains", "gain_path", "gain_class", "make_controller",
           "register_controller"]

GAIN_DIR = CONFIG_DIR / "gains"


#: The one list of controllers: name -> (module, gains class, factory(gains, vehicle, gravity)).
#: simulate, reproduce, tune, fly and replay take their --controller choices from it.
_REGISTRY = {
    "smc": ("px4_smc.control.smc", "SmcGains", "smc_controller"),
    "pid-position": ("px4_smc.control.pid", "PidPositionGains", "pid_position_controller"),
    "pid-rate": ("px4_smc.control.pid", "PidRateGains", "pid_rate_controller"),
    "asmc": ("px4_smc.control.asmc", "AsmcGains", "asmc_controller"),
}


def _lookup(name: str) -> tuple[type, Callable[..., Any]]:
    import importlib

    mod, cls, factory = _REGISTRY[name]
    m = importlib.import_module(mod)
    return getattr(m, cls), getattr(m, factory)


#: The shipped controllers (the command line's choices; :func:`controllers` adds any registered later).
CONTROLLERS = tuple(_REGISTRY)


def controllers() -> tuple[str, ...]:
    """Every controller known now: the shipped ones and those of :func:`register_controller`."""
    return tuple(_REGISTRY)


def register_controller(name: str, module: str, gains_class: str, factory: str) -> None:
    """Make a law in ``module`` known to gain files and :func:`make_controller` (a new law: one new file).

    ``factory(gains, vehicle, gravity)`` returns a controller with ``initial_state()``
    and ``step(state, est, sp, dt)`` (:mod:`px4_smc.control.base`); ``gains_class``
    is a frozen dataclass of floats whose fields a gain file's ``gains:`` sets.
    Names registered after start-up are not among the command line's choices.
    """
    if not name or name in _REGISTRY:
        raise ValueError(f"controller: expected a new name, got {name!r}")
    _REGISTRY[name] = (module, gains_class, factory)


def gain_class(controller: str) -> type:
    """The gains dataclass of a registered controller (KeyError if unknown)."""
    return _lookup(controller)[0]


@dataclass(frozen=True)
class LoadedGains:
    """A validated gain file."""

    controller: str
    gains: Any
    source: str
    path: str


def gain_path(controller: str, which: str) -> Path:
    """``paper`` / ``tuned`` / ``robust`` -> the shipped file of ``controller``; else ``which`` as a path."""
    if which in ("paper", "tuned", "robust"):
        return GAIN_DIR / f"{controller.replace('-', '_')}_{which}.yaml"
    return Path(which)


def px4_gain_path(controller: str, airframe: str) -> Path:
    """The gains tuned for ``controller`` through PX4's inner loop on a PX4 airframe
    (``<controller>_px4_<airframe>.yaml``, e.g. ``smc_px4_sih_quadx.yaml``; it may not exist)."""
    return GAIN_DIR / f"{controller.replace('-', '_')}_px4_{airframe}.yaml"


def px4_tuned_gains(controller: str, which: str, airframe: str | None) -> str:
    """What ``--gains which`` means when ``controller`` flies PX4 airframe ``airframe`` (its name).

    The one rule ``fly`` and ``simulate --airframe`` share: ``tuned`` is the controller's
    :func:`px4_gain_path` for that airframe when that file ships (the SMC's and the adaptive SMC's
    ``*_px4_<airframe>.yaml``), else ``which`` as given (``tuned``: the controller's ``*_tuned.yaml``).
    """
    if which == "tuned" and airframe is not None:
        path = px4_gain_path(controller, airframe)
        if path.exists():
            return str(path)
    return which


def load_gains(path: str | os.PathLike[str], controller: str | None = None) -> LoadedGains:
    """Load and validate a gain file.

    Parameters
    ----------
    path : path-like
    controller : str, optional
        If given, the file must be for this controller.

    Raises
    ------
    ConfigError
    """
    data = read_yaml(path)
    f = str(path)
    if not isinstance(data, dict):
        raise ConfigError(f, "", "a mapping with keys controller, gains", data)
    for k in data:
        if k not in ("controller", "source", "gains"):
            raise ConfigError(f, str(k), "a known key (one of: controller, source, gains)", "unknown key")
    name = data.get("controller")
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ConfigError(f, "controller", "one of " + ", ".join(_REGISTRY), name)
    if controller is not None and name != controller:
        raise ConfigError(f, "controller", f"gains for {controller}", name)
    cls, _ = _lookup(name)
    gains = build(cls, data.get("gains"), f, "gains")
    src = data.get("source", "")
    return LoadedGains(controller=name, gains=gains, source=str(src), path=f)


def make_controller(loaded: LoadedGains, cfg: Config, allow_unstable: bool = False):
    """Build the controller of a gain file for the configured vehicle.

    For the SMC and the adaptive SMC the stability conditions of section 2.2 are checked first;
    a violating file is refused (ConfigError naming the condition) unless
    ``allow_unstable``.
    """
    _, factory = _lookup(loaded.controller)
    if loaded.controller in ("smc", "asmc"):  # the ASMC keeps the SMC's surfaces and conditions
        try:
            check_stability(loaded.gains, cfg.vehicle, allow_unstable)
        except ValueError as exc:
            raise ConfigError(loaded.path, "gains", str(exc).split("expected ", 1)[1]) from None
    return factory(loaded.gains, cfg.vehicle, cfg.home.gravity)


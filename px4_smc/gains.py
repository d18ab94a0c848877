"""Gain files (``configs/gains/*.yaml``) -> controllers.

A gain file names its controller and holds its gains::

    controller: smc          # smc | pid-position | pid-rate
    source: "paper, Table 7"
    gains: {a1: 3.5524, ...}

``--gains paper`` and ``--gains tuned`` name the shipped files
``configs/gains/<controller>_<paper|tuned>.yaml``; anything else is a path.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .config import CONFIG_DIR, ConfigError, build, read_yaml
from .params import Config

__all__ = ["GAIN_DIR", "LoadedGains", "CONTROLLERS", "load_gains", "gain_path", "make_controller"]

GAIN_DIR = CONFIG_DIR / "gains"


#: controller name -> (module, gains class, factory(gains, vehicle, gravity))
_REGISTRY = {
    "smc": ("px4_smc.control.smc", "SmcGains", "smc_controller"),
    "pid-position": ("px4_smc.control.pid", "PidPositionGains", "pid_position_controller"),
    "pid-rate": ("px4_smc.control.pid", "PidRateGains", "pid_rate_controller"),
}


def _lookup(name: str) -> tuple[type, Callable[..., Any]]:
    import importlib

    mod, cls, factory = _REGISTRY[name]
    m = importlib.import_module(mod)
    return getattr(m, cls), getattr(m, factory)


CONTROLLERS = ("smc", "pid-position", "pid-rate")


@dataclass(frozen=True)
class LoadedGains:
    """A validated gain file."""

    controller: str
    gains: Any
    source: str
    path: str


def gain_path(controller: str, which: str) -> Path:
    """``paper`` / ``tuned`` -> the shipped file of ``controller``; else ``which`` as a path."""
    if which in ("paper", "tuned"):
        return GAIN_DIR / f"{controller.replace('-', '_')}_{which}.yaml"
    return Path(which)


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

    For the SMC the stability conditions of section 2.2 are checked first;
    a violating file is refused (ConfigError naming the condition) unless
    ``allow_unstable``.
    """
    _, factory = _lookup(loaded.controller)
    if loaded.controller == "smc":
        from .control.smc import check_stability

        try:
            check_stability(loaded.gains, cfg.vehicle, allow_unstable)
        except ValueError as exc:
            raise ConfigError(loaded.path, "gains", str(exc).split("expected ", 1)[1]) from None
    return factory(loaded.gains, cfg.vehicle, cfg.home.gravity)


"""What every command module shares: user errors, config options, gain resolution.

Kept apart from :mod:`px4_smc.cli` so command modules never import the
entry point that imports them.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from ..config import ConfigError, load_config
from ..gains import gain_path, load_gains

__all__ = ["UserError", "add_config_args", "config_from_args", "resolve_gains"]


class UserError(Exception):
    """A problem with the user's input that is not a config key (one line, exit 2)."""


def add_config_args(p: argparse.ArgumentParser) -> None:
    """The options every command that loads the configuration takes."""
    p.add_argument("--config-dir", metavar="DIR", help="folder of section YAML files (default: configs/)")
    p.add_argument(
        "--config", metavar="SECTION=FILE", action="append", default=[],
        help="replace one section's file, e.g. --config vehicle=my_vehicle.yaml (repeatable)",
    )
    p.add_argument(
        "--set", metavar="KEY=VALUE", action="append", default=[], dest="sets",
        help="override one key, e.g. --set vehicle.mass=1.0 (repeatable)",
    )


def config_from_args(args: argparse.Namespace, extra_sets: Sequence[str] = ()):
    """Load the configuration named by :func:`add_config_args` options."""
    files = {}
    for item in args.config:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ConfigError("--config", item, "SECTION=FILE, e.g. vehicle=my_vehicle.yaml")
        files[name] = path
    return load_config(args.config_dir, files, list(args.sets) + list(extra_sets))


def resolve_gains(controller: str, which: str):
    """Load ``paper``/``tuned``/path gains; ``tuned`` falls back to ``paper`` if none ship."""
    path = gain_path(controller, which)
    if which == "tuned" and not path.exists():
        print(f"px4-smc: note: no tuned gains ship for {controller}; using the paper's", file=sys.stderr)
        path = gain_path(controller, "paper")
    if not path.exists():
        raise UserError(f"{path}: expected a gain file for {controller}")
    return load_gains(path, controller)

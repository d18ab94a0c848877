"""What every command module shares: user errors, config options, gain resolution.

Kept apart from :mod:`px4_smc.cli` so command modules never import the
entry point that imports them.
"""

from __future__ import annotations

import sys

from ..config import add_config_args, config_from_args  # noqa: F401 - re-exported for the commands
from ..gains import gain_path, load_gains

__all__ = ["UserError", "add_config_args", "config_from_args", "resolve_gains"]


class UserError(Exception):
    """A problem with the user's input that is not a config key (one line, exit 2)."""


def resolve_gains(controller: str, which: str):
    """Load ``paper``/``tuned``/path gains; ``tuned`` falls back to ``paper`` if none ship."""
    path = gain_path(controller, which)
    if which == "tuned" and not path.exists():
        print(f"px4-smc: note: no tuned gains ship for {controller}; using the paper's", file=sys.stderr)
        path = gain_path(controller, "paper")
    if not path.exists():
        raise UserError(f"{path}: expected a gain file for {controller}")
    return load_gains(path, controller)

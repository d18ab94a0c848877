"""What every command module shares: user errors, config options, gain resolution.

Kept apart from :mod:`px4_smc.cli` so command modules never import the
entry point that imports them.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Callable

from ..config import add_config_args, config_from_args  # noqa: F401 - re-exported for the commands
from ..gains import gain_path, load_gains

__all__ = ["UserError", "add_config_args", "config_from_args", "resolve_gains", "number", "OneLineParser"]


class UserError(Exception):
    """A problem with the user's input that is not a config key (one line, exit 2)."""


def number(kind: type = float, *, gt: float | None = None, ge: float | None = None,
           le: float | None = None) -> Callable[[str], float]:
    """An argparse ``type=``: a finite ``kind`` (float or int) within the bounds, else a one-line error."""
    bounds = " and ".join(f"{op} {v:g}" for op, v in ((">", gt), (">=", ge), ("<=", le)) if v is not None)
    want = f"{'an integer' if kind is int else 'a finite number'}{' ' + bounds if bounds else ''}"

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {want}, got {text!r}") from None
        if not math.isfinite(v) or (gt is not None and not v > gt) or (ge is not None and not v >= ge) \
                or (le is not None and not v <= le):
            raise argparse.ArgumentTypeError(f"expected {want}, got {text!r}")
        return v

    parse.__name__ = kind.__name__  # argparse names the type in some messages
    return parse


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (``prog: error: ...``) and exit code 2."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def resolve_gains(controller: str, which: str):
    """Load ``paper``/``tuned``/path gains; ``tuned`` falls back to ``paper`` if none ship."""
    path = gain_path(controller, which)
    if which == "tuned" and not path.exists():
        print(f"px4-smc: note: no tuned gains ship for {controller}; using the paper's", file=sys.stderr)
        path = gain_path(controller, "paper")
    if not path.exists():
        raise UserError(f"{path}: expected a gain file for {controller}")
    return load_gains(path, controller)

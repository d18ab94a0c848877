"""The ``px4-smc`` command: thin adapters over the package.

Bad input (a config, a gain file, a scenario, a log) ends with one line on
stderr naming the file and key, and exit code 2; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Callable, Sequence

from .commands.common import OneLineParser, UserError, add_config_args, config_from_args
from .config import ConfigError, to_plain

__all__ = ["main", "UserError", "add_config_args", "config_from_args"]


def _cmd_config_show(args: argparse.Namespace) -> int:
    cfg = config_from_args(args)
    plain = to_plain(cfg)
    if args.json:
        print(json.dumps(plain, indent=2))
    else:
        import yaml

        print(yaml.safe_dump(plain, sort_keys=False).rstrip())
    return 0


def _build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="px4-smc",
        description="Sliding-mode control with disturbance observers for PX4 quadrotors "
        "(Drones 2022): simulate, tune, fly over MAVLink, replay logs.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p_cfg = sub.add_parser("config", help="inspect the configuration",
                           description="Inspect the resolved configuration (Tables 1-5).")
    cfg_sub = p_cfg.add_subparsers(dest="config_command", metavar="ACTION")
    cfg_sub.required = True
    p_show = cfg_sub.add_parser("show", help="print the resolved configuration",
                                description="Print the resolved configuration after --config and --set.")
    add_config_args(p_show)
    p_show.add_argument("--json", action="store_true", help="print JSON instead of YAML")
    p_show.set_defaults(func=_cmd_config_show)

    for register in _command_modules():
        register(sub)
    return parser


def _command_modules() -> list[Callable[[argparse._SubParsersAction], None]]:
    """Each command family registers its own subparser (kept in its own module)."""
    from . import commands

    return commands.REGISTRARS


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``px4-smc`` console script."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except (ConfigError, UserError) as exc:
        print(f"px4-smc: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("px4-smc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `px4-smc ... | head`: the reader left, nothing to report
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - keep the interpreter's final flush quiet
        except OSError:
            pass
        return 0
    except OSError as exc:  # a full disk, a read-only folder: one line, the output file untouched
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"px4-smc: I/O error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

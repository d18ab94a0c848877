"""CLI command families, one module each; each exposes ``register(subparsers)``.

A new command is a new module here plus one line in ``REGISTRARS``.
"""

from __future__ import annotations

from . import reproduce, simulate

REGISTRARS: list = [
    simulate.register,
    reproduce.register,
]

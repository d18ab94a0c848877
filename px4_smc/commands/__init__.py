"""CLI command families, one module each; each exposes ``register(subparsers)``.

A new command is a new module here plus one line in ``REGISTRARS``.
"""

from __future__ import annotations

from . import campaign, fake_vehicle, fly, replay, reproduce, simulate, tune

REGISTRARS: list = [
    simulate.register,
    reproduce.register,
    fly.register,
    tune.register,
    fake_vehicle.register,
    replay.register,
    campaign.register,
]

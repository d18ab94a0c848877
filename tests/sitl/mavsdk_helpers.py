"""What the MAVSDK tests of the fake vehicle share."""

from __future__ import annotations

from px4_smc.link.helpers import first_matching


async def first(gen, cond=lambda x: True, timeout=5.0):
    """The first item of a MAVSDK subscription that satisfies ``cond``, within ``timeout`` s."""
    return await first_matching(gen, cond, timeout)

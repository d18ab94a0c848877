"""What the MAVSDK tests of the fake vehicle share."""

from __future__ import annotations

import asyncio


async def first(gen, cond=lambda x: True, timeout=5.0):
    """The first item of a MAVSDK subscription that satisfies ``cond``, within ``timeout`` s."""
    async def run():
        async for x in gen:
            if cond(x):
                return x
    return await asyncio.wait_for(run(), timeout)

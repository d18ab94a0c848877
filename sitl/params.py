"""The fake vehicle's parameters, as PX4 serves them over MAVLink.

Floats travel as MAV_PARAM_TYPE_REAL32; integers as MAV_PARAM_TYPE_INT32
encoded *bytewise* in the float field (PX4's convention, which MAVSDK and
QGroundControl expect for a PX4 autopilot).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = ["ParamSpec", "ParamTable", "REAL32", "INT32", "encode_value", "decode_value"]

REAL32 = 9  # MAV_PARAM_TYPE_REAL32
INT32 = 6  # MAV_PARAM_TYPE_INT32


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 chars), default, MAVLink type, unit, meaning and valid range.

    A PARAM_SET (or NAMED_VALUE_FLOAT) outside ``[min, max]`` is refused: a finite but absurd
    value (a mass of 3e38 kg, a 3e38 m/s wind) would otherwise make the plant non-finite.
    """

    name: str
    default: float
    type: int = REAL32
    unit: str = ""
    doc: str = ""
    min: float = float("-inf")
    max: float = float("inf")


def encode_value(value: float, ptype: int) -> float:
    """The PARAM_VALUE.param_value float for a value (bytewise for INT32)."""
    if ptype == INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_value(raw: float, ptype: int) -> float:
    """Inverse of :func:`encode_value`; a REAL32 write to an INT32 parameter is rounded."""
    if ptype == INT32:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(raw)


class ParamTable:
    """Ordered parameters with values; ``index`` is the PARAM_VALUE.param_index."""

    def __init__(self, specs):
        self.specs = {s.name: s for s in specs}
        self.names = list(self.specs)
        self.values = {s.name: float(s.default) for s in specs}
        self._index = {n: i for i, n in enumerate(self.names)}  # 920 names: list.index made a full list O(n^2)

    def __len__(self) -> int:
        return len(self.names)

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __contains__(self, name: str) -> bool:
        return name in self.values

    def in_range(self, name: str, value: float) -> bool:
        """``value`` is finite and inside the parameter's ``[min, max]``."""
        spec = self.specs[name]
        return spec.min <= value <= spec.max and value == value and abs(value) != float("inf")

    def index(self, name: str) -> int:
        """Position of ``name`` in the list (PARAM_VALUE.param_index)."""
        return self._index[name]

    def set(self, name: str, value: float) -> float:
        """Set a value (ints are rounded); returns the stored value."""
        spec = self.specs[name]
        v = float(round(value)) if spec.type == INT32 else float(value)
        self.values[name] = v
        return v

"""The paper's experiments (section 3) as data: references, disturbances, wind.

A scenario YAML (``configs/scenarios/*.yaml``) gives, per axis, a sum of
reference terms with analytic derivatives (the feed-forward des_x-dot,
des_x-ddot of eq. 9 and 16 come from here), optionally the flower trajectory
of 3.1.3, and the wind and disturbance profiles of section 3.2.

Positions are NED (m): "rise to 20 m" is ``z: -20``; yaw is given in degrees
in YAML and held in rad here.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from .config import CONFIG_DIR, ConfigError, build, read_yaml, shipped_or_path
from .control.base import Setpoint
from .model.disturbances import Disturbances
from .model.profiles import Profile
from .params import quantity

__all__ = [
    "RefTerm",
    "Flower",
    "Scenario",
    "SCENARIO_DIR",
    "list_scenarios",
    "load_scenario",
    "reference",
]

SCENARIO_DIR = CONFIG_DIR / "scenarios"


@dataclass(frozen=True)
class RefTerm:
    """One reference term of an axis.

    ``step``: 0 before t0, ``value`` after (no feed-forward: a step is not a
    trajectory). ``ramp``: ``slope`` (unit/s) from t0 until ``t1`` (forever if
    unset), then held; its rate is fed forward.
    """

    type: Literal["step", "ramp"] = field(metadata={"unit": "-", "doc": "step or ramp"})
    t0: float = quantity("s", ge=0.0, doc="start time")
    value: float = quantity("m or deg", default=0.0, doc="step size")
    slope: float = quantity("m/s or deg/s", default=0.0, doc="ramp slope")
    t1: float | None = quantity("s", default=None, doc="end of the ramp")

    def __post_init__(self) -> None:
        if self.t1 is not None and not self.t1 >= self.t0:
            raise ValueError("t1: expected a time >= t0")

    def at(self, t: float) -> tuple[float, float]:
        """(value, rate) of this term at time t (s)."""
        if t < self.t0:
            return 0.0, 0.0
        if self.type == "step":
            return self.value, 0.0
        end = self.t1 if self.t1 is not None else math.inf
        if t < end:
            return self.slope * (t - self.t0), self.slope
        return self.slope * (end - self.t0), 0.0


@dataclass(frozen=True)
class Flower:
    """Section 3.1.3: x = A cos(-w1 t + p1) sin(w2 t - p2), y = A sin(w1 t - p1) sin(w2 t - p2).

    Active from ``t_start``; before it the horizontal reference is 0 (the
    printed phases make both 0 at t = 30 s, where the paper starts tracking).
    """

    t_start: float = quantity("s", ge=0.0, default=30.0, doc="start of tracking")
    amplitude: float = quantity("m", gt=0.0, default=10.0, doc="A")
    w1: float = quantity("rad/s", default=0.125, doc="slow frequency")
    p1: float = quantity("rad", default=3.75, doc="slow phase")
    w2: float = quantity("rad/s", default=0.25, doc="fast frequency")
    p2: float = quantity("rad", default=7.5, doc="fast phase")

    def at(self, t: float) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """((x, y), (vx, vy), (ax, ay)) at time t (s), analytically."""
        if t < self.t_start:
            return (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)
        A, w1, w2 = self.amplitude, self.w1, self.w2
        a, b = w1 * t - self.p1, w2 * t - self.p2  # cos(-w1 t + p1) = cos(a)
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        x = A * ca * sb
        y = A * sa * sb
        vx = A * (-w1 * sa * sb + w2 * ca * cb)
        vy = A * (w1 * ca * sb + w2 * sa * cb)
        ax = A * (-(w1**2 + w2**2) * ca * sb - 2 * w1 * w2 * sa * cb)
        ay = A * (-(w1**2 + w2**2) * sa * sb + 2 * w1 * w2 * ca * cb)
        return (x, y), (vx, vy), (ax, ay)


@dataclass(frozen=True)
class Scenario:
    """One experiment of section 3."""

    name: str = field(metadata={"unit": "-", "doc": "short name"})
    duration: float = quantity("s", gt=0.0, le=3600.0,
                               doc="length of the run (at most 1 h: the time series are kept in memory)")
    description: str = field(default="", metadata={"unit": "-", "doc": "what the paper does"})
    section: str = field(default="", metadata={"unit": "-", "doc": "paper section"})
    x: tuple[RefTerm, ...] = field(default=(), metadata={"unit": "m", "doc": "des_x terms, NED"})
    y: tuple[RefTerm, ...] = field(default=(), metadata={"unit": "m", "doc": "des_y terms, NED"})
    z: tuple[RefTerm, ...] = field(default=(), metadata={"unit": "m", "doc": "des_z terms, NED (up is negative)"})
    yaw: tuple[RefTerm, ...] = field(default=(), metadata={"unit": "deg", "doc": "des_psi terms"})
    flower: Flower | None = field(default=None, metadata={"unit": "-", "doc": "section 3.1.3 trajectory"})
    start: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0),
                                              metadata={"unit": "m", "doc": "start position, NED"})
    wind: Profile = field(default_factory=Profile, metadata={"unit": "m/s", "doc": "wind profile, NED"})
    disturbances: Disturbances = field(default_factory=Disturbances,
                                       metadata={"unit": "-", "doc": "force and torque disturbances"})
    metrics: Literal["step", "tracking", "hold"] = field(
        default="step", metadata={"unit": "-", "doc": "what to score"})
    hold_from: float = quantity("s", ge=0.0, default=0.0, doc="hold scoring starts (hold metrics)")


def reference(sc: Scenario, t: float) -> Setpoint:
    """The scenario's Setpoint at time ``t`` (s), with analytic feed-forward."""
    pos = [0.0, 0.0, 0.0]
    vel = [0.0, 0.0, 0.0]
    acc = [0.0, 0.0, 0.0]
    for i, terms in enumerate((sc.x, sc.y, sc.z)):
        for term in terms:
            p, v = term.at(t)
            pos[i] += p
            vel[i] += v
    if sc.flower is not None:
        (fx, fy), (fvx, fvy), (fax, fay) = sc.flower.at(t)
        pos[0] += fx
        pos[1] += fy
        vel[0] += fvx
        vel[1] += fvy
        acc[0] += fax
        acc[1] += fay
    yaw = yaw_rate = 0.0
    for term in sc.yaw:
        p, v = term.at(t)
        yaw += p
        yaw_rate += v
    return Setpoint(position=(pos[0], pos[1], pos[2]), velocity=(vel[0], vel[1], vel[2]),
                    acceleration=(acc[0], acc[1], acc[2]),
                    yaw=math.radians(yaw), yaw_rate=math.radians(yaw_rate))


def list_scenarios(directory: str | os.PathLike[str] | None = None) -> list[str]:
    """Names of the shipped scenarios (file stems in configs/scenarios)."""
    d = Path(directory) if directory is not None else SCENARIO_DIR
    return sorted(p.stem for p in d.glob("*.yaml"))


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """Load a scenario by name (``step``) or path; errors are ConfigError (one line)."""
    p = shipped_or_path(name_or_path, SCENARIO_DIR, "scenario")
    return build(Scenario, read_yaml(p), str(p))

"""The offboard node: link + state estimate + scenario + controller + safety.

* :mod:`.node` — the asyncio :class:`OffboardNode` (start-up, control on telemetry, failsafes);
* :mod:`.laws` — builds the imported position laws for a vehicle profile, one supervised step;
* :mod:`.supervisor` — pure safety functions (finite, tilt-limited, thrust in [0, 1], geofence);
* :mod:`.profile` — vehicle profiles and their thrust models (``configs/vehicles``);
* :mod:`.px4` — PX4's MAVLink conventions (custom modes, type masks, parameters);
* :mod:`.flight` — one whole flight (optionally with the bundled fake vehicle) -> scored metrics.
"""

from .laws import build_position_law, control_step
from .node import FlightRecord, FlightResult, NodeConfig, OffboardNode, fly
from .profile import VehicleProfile, list_profiles, load_profile
from .supervisor import SafeAttitude, SafetyLimits, inside_geofence, supervise_attitude, supervise_position

__all__ = [
    "build_position_law", "control_step",
    "FlightRecord", "FlightResult", "NodeConfig", "OffboardNode", "fly",
    "VehicleProfile", "list_profiles", "load_profile",
    "SafeAttitude", "SafetyLimits", "inside_geofence", "supervise_attitude", "supervise_position",
]

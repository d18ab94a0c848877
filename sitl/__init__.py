"""A MAVLink-speaking fake PX4 multicopter on the paper's plant (stands in for PX4 SITL).

* :class:`sitl.core.VehicleCore` - the MAVLink adapter over the stepping core: plant, sensors,
  estimator and PX4's loops, without sockets or clocks (drive it with ``handle`` and ``advance``),
  composing :mod:`sitl.commander` (modes and arming), :mod:`sitl.commands` (COMMAND_*),
  :mod:`sitl.setpoints` (offboard setpoints), :mod:`sitl.param_service` (parameters),
  :mod:`sitl.streams` (stream schedule), :mod:`sitl.telemetry` and :mod:`sitl.flightlog` (ULog);
* :class:`sitl.vehicle.FakeVehicle` - the asyncio endpoint: links from MAVSDK-style
  URLs, real-time / accelerated / lockstep clock;
* PX4's MAVLink services besides commands and parameters, each in its own module:
  :mod:`sitl.mission` (mission protocol), :mod:`sitl.navigator` (Mission mode and its
  feasibility checks), :mod:`sitl.logserver` (LOG_* download of the ULogs), :mod:`sitl.ftp`
  (MAVLink FTP), :mod:`sitl.px4_defaults` (PX4 SIH's parameter set as data).
  docs/fake-vehicle.md tabulates what is implemented.
"""

from .core import STREAM_RATES_GCS, STREAM_RATES_ONBOARD, VehicleCore
from .modes import base_mode, custom_mode

__all__ = ["VehicleCore", "FakeVehicle", "STREAM_RATES_ONBOARD", "STREAM_RATES_GCS", "custom_mode", "base_mode"]


def __getattr__(name):
    if name == "FakeVehicle":
        from .vehicle import FakeVehicle

        return FakeVehicle
    raise AttributeError(name)

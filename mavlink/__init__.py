"""MAVLink link to a vehicle (pymavlink, MAVLink 2): no learning in here.

`Vehicle` runs the start-up sequence against ArduPilot or PX4, streams position setpoints,
enforces the geofence, the speed limit and the hold-then-land failsafe, and lands and disarms
at the end; `MavLink` is the connection under it; `vehicle_sim` is a simulated autopilot for
tests. Frames: callers speak z-up ENU metres; this package converts to NED on the wire.
"""

from typing import Any

__all__ = ["CommandRejected", "Geofence", "StartupError", "Vehicle", "VehicleConfig"]

_HOMES = {
    "CommandRejected": "safety",
    "Geofence": "safety",
    "StartupError": "vehicle",
    "Vehicle": "vehicle",
    "VehicleConfig": "vehicle",
}


def __getattr__(name: str) -> Any:
    """The public names, imported on first use: importing `mavlink` does not import pymavlink."""
    if name not in _HOMES:
        raise AttributeError(f"module 'mavlink' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)

"""MAVLink link to a vehicle (pymavlink, MAVLink 2): no learning in here.

`Vehicle` runs the start-up sequence against ArduPilot or PX4, streams position setpoints,
enforces the geofence, the speed limit and the hold-then-land failsafe, and lands and disarms
at the end; `MavLink` is the connection under it; `vehicle_sim` is a simulated autopilot for
tests. Frames: callers speak z-up ENU metres; the bridge converts to NED on the wire.
"""

from .safety import CommandRejected, Geofence
from .vehicle import StartupError, Vehicle, VehicleConfig

__all__ = ["CommandRejected", "Geofence", "StartupError", "Vehicle", "VehicleConfig"]

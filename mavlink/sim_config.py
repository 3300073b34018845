"""The vehicle simulator's options (`python -m mavlink.vehicle_sim`, `becca vehicle-sim`).

Apart from `vehicle_sim`, which imports pymavlink, so the command line can read them cheaply.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["SimConfig"]


@dataclass
class SimConfig:
    """A MAVLink 2 vehicle simulator that answers as ArduCopter (or PX4) does; for tests only."""

    listen: str = "tcpin:127.0.0.1:5760"
    """Where to listen: tcpin:HOST:PORT (one client at a time) or udpin:HOST:PORT."""
    autopilot: Literal["ardupilot", "px4"] = "ardupilot"
    """Which autopilot to answer as."""
    estimator_delay_s: float = 2.0
    """Seconds after start before the estimator's flags report a position."""
    arm_delay_s: float = 1.0
    """Further seconds during which arming is still refused with "Need Position Estimate"
    although the flags look fine (as ArduCopter does while its EKF settles)."""
    kp: float = 3.0
    """Position gain: desired speed per metre of error, 1/s."""
    max_speed: float = 5.0
    """Largest speed, m/s."""
    max_accel: float = 10.0
    """Largest acceleration, m/s^2."""
    land_speed: float = 1.0
    """Descent rate in LAND, m/s."""
    mute_after_s: float = 0.0
    """Stop sending anything this many seconds after the first arming (0: never)."""
    mute_for_s: float = 0.0
    """How long the silence lasts."""
    failsafe_after_s: float = 0.0
    """Lose the simulated sensors this many seconds after the first arming: say "No valid data
    from Baro 0" and land, as a starved PX4 SITL's failsafe did (0: never)."""
    report_every_s: float = 5.0
    """Log the setpoint rate received this often while setpoints come."""
    log_level: str = "INFO"
    """Logging level."""

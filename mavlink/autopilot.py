"""What differs between autopilots: the guided mode, the landing mode, how take-off works.

ArduPilot (ArduCopter) flies external position targets in GUIDED and takes off with
MAV_CMD_NAV_TAKEOFF; PX4 flies them in OFFBOARD, which it refuses to enter (and leaves) unless
setpoints are already streaming, and takes off by a setpoint above the ground. Both refuse to arm
for a while after start-up until their estimator has a position ("PreArm: Need Position
Estimate" on ArduPilot, although its EKF flags may already look fine), so arming is retried
while the refusal is one that time cures.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from .mav import mavlink

__all__ = [
    "ESTIMATOR_READY_FLAGS",
    "Flavour",
    "RetryPolicy",
    "estimator_ready",
    "flavour_of",
    "retryable",
]


class Flavour(enum.Enum):
    """The autopilot family, from the vehicle's heartbeat."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"

    @property
    def guided_mode(self) -> str:
        """The mode that follows SET_POSITION_TARGET_LOCAL_NED (pymavlink's mode names)."""
        return "GUIDED" if self is Flavour.ARDUPILOT else "OFFBOARD"

    @property
    def land_mode(self) -> str:
        """The mode that lands where the vehicle is."""
        return "LAND"

    @property
    def telemetry(self) -> tuple[int, ...]:
        """Messages to ask for with SET_MESSAGE_INTERVAL: only those this autopilot streams.

        ArduPilot sends STATUSTEXT whatever is asked (and refuses an interval for it); PX4 has
        no EKF_STATUS_REPORT (ArduPilot's) and refuses one for it. Both send
        EXTENDED_SYS_STATE, whose landed state says when the vehicle is on the ground.
        """
        common = (
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
            mavlink.MAVLINK_MSG_ID_ATTITUDE,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS,
            mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        )
        if self is Flavour.ARDUPILOT:
            return (*common, mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT)
        return (*common, mavlink.MAVLINK_MSG_ID_STATUSTEXT)

    @property
    def setpoints_before_mode(self) -> bool:
        """PX4 needs a setpoint stream before it accepts OFFBOARD; ArduPilot does not."""
        return self is Flavour.PX4


def flavour_of(autopilot: int) -> Flavour:
    """The flavour of a heartbeat's `autopilot` field; raises `ValueError` for others."""
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return Flavour.ARDUPILOT
    if autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return Flavour.PX4
    raise ValueError(
        f"vehicle autopilot {autopilot} is neither ArduPilot"
        f" ({mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA}) nor PX4 ({mavlink.MAV_AUTOPILOT_PX4})"
    )


ESTIMATOR_READY_FLAGS = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_VERT_ABS
)
"""EKF_STATUS_REPORT flags that must all be set before a local position means anything."""
ESTIMATOR_BAD_FLAGS = mavlink.EKF_CONST_POS_MODE | mavlink.EKF_UNINITIALIZED
"""Flags that say the estimator has no real position yet."""

RETRYABLE_REFUSALS = (
    "need position estimate",
    "waiting for",
    "ekf",
    "gps",
    "ahrs",
    "not healthy",
    "compass",
    "initialising",
    "initializing",
    "not initialised",
    "not initialized",
    "inconsistent",
)
"""Lower-case pieces of STATUSTEXT refusals that go away by themselves as the autopilot settles
(ArduCopter SITL answers an arm in its first seconds with "Arm: System not initialised", then
"Arm: Accels inconsistent" while its IMUs warm up)."""


def estimator_ready(flags: int) -> bool:
    """True when an EKF_STATUS_REPORT's flags give a usable local position."""
    return (flags & ESTIMATOR_READY_FLAGS) == ESTIMATOR_READY_FLAGS and not (
        flags & ESTIMATOR_BAD_FLAGS
    )


def retryable(refusal: str) -> bool:
    """True for a refusal that waiting cures (estimator, GPS); False for one a person must fix."""
    text = refusal.lower()
    return any(piece in text for piece in RETRYABLE_REFUSALS)


@dataclass(frozen=True)
class RetryPolicy:
    """How often and how long a refused step of the start-up sequence is tried again."""

    attempts: int = 30
    """Tries before giving up (arming right after boot can take tens of seconds)."""
    wait_s: float = 1.0
    """Pause between tries."""

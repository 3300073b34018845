"""Safety limits no agent can override: the geofence, the speed limit, the command check.

Every target the link is asked to fly to passes `check_target` (a bad one is rejected and
never reaches the vehicle), then `Geofence.clamp` (a target outside the box is moved onto
its surface, and the caller logs it); the streamed setpoint then walks towards the target no
faster than `max_speed` (`step_towards`), so even a far target is approached slowly. All in
ENU metres, from the vehicle's EKF origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.errors import BeccaError

__all__ = ["CommandRejected", "Geofence", "check_target", "step_towards"]


class CommandRejected(BeccaError, ValueError):
    """A target for the vehicle was malformed (wrong shape, NaN, inf): it is never sent."""


@dataclass(frozen=True)
class Geofence:
    """An axis-aligned box (ENU, m) the vehicle's setpoints must stay inside."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def __post_init__(self) -> None:
        if any(lo >= hi for lo, hi in zip(self.low, self.high, strict=True)):
            raise ValueError(
                f"geofence low must be below high per axis, got {self.low}, {self.high}"
            )
        if self.low[2] < 0:
            raise ValueError(f"geofence floor must be at or above the ground, got z={self.low[2]}")

    def clamp(self, p: np.ndarray) -> tuple[np.ndarray, bool]:
        """The nearest point of the box to `p`, and whether `p` had to be moved."""
        clamped = np.clip(p, self.low, self.high)
        return clamped, not np.array_equal(clamped, p)


def check_target(target: object) -> np.ndarray:
    """A target as a float64 (3,) array; raises `CommandRejected` naming what is wrong.

    Args:
        target: Anything a caller passes as a position (from the bus, ultimately).
    """
    try:
        p = np.asarray(target, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise CommandRejected(f"target {target!r} is not a position: {e}") from None
    if p.shape != (3,):
        raise CommandRejected(f"target must have shape (3,), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise CommandRejected(f"target must be finite, got {p.tolist()}")
    return p


def step_towards(current: np.ndarray, goal: np.ndarray, max_speed: float, dt: float) -> np.ndarray:
    """The setpoint one stream period later: towards `goal`, at most `max_speed * dt` away.

    Args:
        current: The setpoint streamed last (ENU, m).
        goal: Where the vehicle should end up (already checked and clamped).
        max_speed: Largest setpoint speed, m/s.
        dt: Time since the last setpoint, s.
    """
    delta = goal - current
    distance = float(np.linalg.norm(delta))
    reach = max_speed * dt
    if distance <= reach or distance == 0.0:
        return goal.copy()
    return current + delta * (reach / distance)

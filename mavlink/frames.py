"""Frame conversion at the vehicle boundary: z-up ENU (MuJoCo, our worlds) to NED (MAVLink).

ENU: x east, y north, z up. MAVLink's LOCAL_NED: x north, y east, z down, from the EKF origin.
x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu; the map is its own inverse. `mavlink` keeps its own
copy so it imports nothing but `schemas` (the worlds' `quad_grid` has the same pair).
"""

from __future__ import annotations

import numpy as np

__all__ = ["enu_to_ned", "ned_to_enu"]

_SWAP = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Swaps the horizontal axes and flips z: symmetric, and its own inverse."""


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """A position or velocity from ENU (z up) to NED (z down)."""
    return _SWAP @ np.asarray(v, dtype=np.float64)


def ned_to_enu(v: np.ndarray) -> np.ndarray:
    """A position or velocity from NED to ENU: the same swap and sign."""
    return _SWAP @ np.asarray(v, dtype=np.float64)

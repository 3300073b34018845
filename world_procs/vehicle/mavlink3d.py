"""mavlink3d: a real vehicle over MAVLink flown between the cells of `quad3d`'s grid.

The hardware twin of `quad3d`: the same grid, actions, sensors, reward and interface (so a
checkpoint trained on `quad3d` loads here), flown by an autopilot through `mavlink/` instead of
MuJoCo and a world-side PID. It runs in real time (`world_procs.nodes.vehicle_world`): at start-up
the vehicle takes off and flies to the centre of the lowest cell under it; every `period_s`
(default 1 s, long enough to fly one cell) its measured position is binned into a cell and
published; a command moves the commanded cell (edges stop moves) and the link streams the
cell's centre as position setpoints. A step at whose end the vehicle is not yet in its
commanded cell is counted (`incomplete_moves`), as is a step with no command (`missed_commands`,
the target is held). The geofence is the grid's box plus `FENCE_MARGIN_M`.

Observations: those of `quad3d` (position, target, xyz, velocity, attitude, effort, and the
vehicle's pose as the one body `quad` in body_xyz/body_quat), from LOCAL_POSITION_NED and
ATTITUDE converted to ENU. Episodes never end. Oracle: the grid's.

Version history: v1, first version (pymavlink 2.4.50, ArduCopter and PX4); v2, the vehicle's
pose as `quad3d`'s body pose (`body_xyz`, `body_quat`).
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from schemas.scene import BODY_QUAT, BODY_XYZ
from schemas.specs import ArraySpec

from ..base import Arrays, TaskSpec
from .clocked import ClockedWorld
from .quad3d import Quad3DWorld
from .quad_grid import (
    FAMILY,
    SHAPE,
    QuadGridPreprocess,
    QuadGridReward,
    QuadGridRules,
    cell_to_position,
    grid_oracle,
    position_to_cell,
)

if TYPE_CHECKING:  # the link (pymavlink) is imported only when a vehicle is flown
    from mavlink.vehicle import Vehicle, VehicleConfig

__all__ = ["FENCE_MARGIN_M", "Mavlink3DWorld", "make_task"]

PERIOD_S = 1.0
"""Seconds per agent step: a one-cell move (1 m) at the link's 3 m/s with room to settle."""
FENCE_MARGIN_M = 0.5
"""Geofence beyond the outer cells' centres, m: half a cell, so a target never leaves the grid."""


def grid_fence() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The geofence box (ENU, m): the grid's cell centres plus the margin."""
    low = cell_to_position(np.zeros(len(SHAPE))) - FENCE_MARGIN_M
    high = cell_to_position(np.array(SHAPE) - 1) + FENCE_MARGIN_M
    return tuple(low.tolist()), tuple(high.tolist())


class Mavlink3DWorld(ClockedWorld):
    """The grid flown by a MAVLink vehicle; the vehicle is reached only in `reset`."""

    family = FAMILY
    obs_spec: ClassVar[dict[str, ArraySpec]] = dict(Quad3DWorld.obs_spec)
    command_spec: ClassVar[dict[str, ArraySpec]] = dict(Quad3DWorld.command_spec)
    on_restart = "reset"

    def __init__(
        self,
        vehicle: VehicleConfig | None = None,
        period_s: float = PERIOD_S,
        abort: threading.Event | None = None,
    ) -> None:
        """Keeps the settings; nothing is opened until `reset`.

        Args:
            vehicle: A `mavlink.vehicle.VehicleConfig` (its geofence is replaced by the grid's).
            period_s: Seconds per agent step.
            abort: A `threading.Event` that gives up a start-up in progress (SIGTERM).
        """
        self.abort = abort
        if period_s <= 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.vehicle_cfg = vehicle
        self.period_s = period_s
        self.rules = QuadGridRules()
        self.vehicle: Vehicle | None = None
        self.log = logging.getLogger("world")
        self._target = np.zeros(len(SHAPE), dtype=np.int64)
        self._effort = 0.0
        self.incomplete_moves = 0
        self.observed = 0

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Starts the vehicle (once): take off, fly to the lowest cell under it; observes.

        The seed is unused: a vehicle starts where it stands.
        """
        if self.vehicle is None:
            from mavlink.vehicle import Vehicle

            if self.vehicle_cfg is None:
                raise ValueError("mavlink3d needs a vehicle: pass --vehicle ADDRESS")
            self.vehicle_cfg.geofence_low, self.vehicle_cfg.geofence_high = grid_fence()
            self.vehicle = Vehicle(self.vehicle_cfg, self.log, self.abort)
            self.vehicle.start(float(cell_to_position(np.zeros(len(SHAPE)))[2]))
            self._target = position_to_cell(self.vehicle.position())
            self.vehicle.go_to(cell_to_position(self._target))
        self._effort = 0.0
        return self.observe()

    def _flying(self) -> Vehicle:
        if self.vehicle is None:
            raise RuntimeError("mavlink3d has no vehicle yet: call reset() first")
        return self.vehicle

    def apply(self, command: Arrays) -> None:
        """Moves the commanded cell by the command's step and sends the vehicle there."""
        self._target = self.rules.move(self._target, command["step"])
        self._effort = float(command["effort"][0])
        self._flying().go_to(cell_to_position(self._target))

    def observe(self) -> Arrays:
        """The measured cell, target, position, velocity and attitude; counts unfinished moves."""
        s = self._flying().link.state
        cell = position_to_cell(s.position)
        self.observed += 1
        if self.observed > 1 and not np.array_equal(cell, self._target):
            self.incomplete_moves += 1
        obs = {
            "position": cell,
            "target": self._target.copy(),
            "xyz": s.position.copy(),
            "velocity": s.velocity.copy(),
            "attitude": s.attitude.copy(),
            "effort": np.array([self._effort]),
            # the measured pose as the twin's one body, so recordings and Rerun show the vehicle
            BODY_XYZ: s.position.astype(np.float32).reshape(1, 3),
            BODY_QUAT: s.attitude.astype(np.float32).reshape(1, 4),
        }
        self._effort = 0.0
        return obs

    def begin(self) -> None:
        """Arms the link's agent-silence failsafe (before the run, the vehicle just hovers)."""
        self._flying().expect_agent()

    def agent_lost(self, gone: bool) -> None:
        """Tells the link's failsafe: hold now, land if the agent stays away."""
        if self.vehicle is not None:
            self.vehicle.agent_lost(gone)

    def stats(self) -> dict[str, Any]:
        """The vehicle's numbers and the moves that had not finished at their step's end."""
        out: dict[str, Any] = {"incomplete_moves": self.incomplete_moves}
        if self.vehicle is not None:
            out |= self.vehicle.stats()
        return out

    def close(self) -> None:
        """Lands, disarms and closes the link (idempotent)."""
        if self.vehicle is not None:
            self.vehicle.close()
            self.vehicle = None


make_task = TaskSpec(
    "mavlink3d", Mavlink3DWorld, QuadGridPreprocess, QuadGridReward, lambda task: grid_oracle()
)
"""The mavlink3d task: the vehicle world with quad3d's preprocessing, reward and oracle."""

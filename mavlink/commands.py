"""The MAVLink package's command: `becca vehicle-sim`, a MAVLink vehicle simulator for tests.

Its options are the simulator's (`sim_config.SimConfig`); pymavlink is imported only when it runs.
"""

from __future__ import annotations

from dataclasses import dataclass

from .sim_config import SimConfig

__all__ = ["VehicleSimCommand"]


@dataclass
class VehicleSimCommand(SimConfig):
    """A MAVLink 2 vehicle simulator that answers as ArduCopter (or PX4) does; for tests only."""

    def main(self) -> int:
        """Runs the simulator until SIGINT or SIGTERM; returns the exit code."""
        from .vehicle_sim import run_sim

        return run_sim(self)

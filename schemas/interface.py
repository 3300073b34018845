"""A run's interface: what sizes and fields every message of the run must have."""

from __future__ import annotations

from dataclasses import dataclass, field

from .specs import ArraySpec

__all__ = ["Interface"]


@dataclass(frozen=True)
class Interface:
    """Sensor, basic-feature and action counts, and the world's observation and command specs.

    Decoding checks incoming messages against it, so a message sized for another world is
    rejected at the door instead of crashing the agent.
    """

    n_sensors: int
    n_actions: int
    n_basic: int = 0
    obs_spec: dict[str, ArraySpec] = field(default_factory=dict)
    command_spec: dict[str, ArraySpec] = field(default_factory=dict)
    sensor_names: tuple[str, ...] = ()
    action_names: tuple[str, ...] = ()
    family: str = ""

    def __post_init__(self) -> None:
        for name in ("n_sensors", "n_actions", "n_basic"):
            if getattr(self, name) < 0:
                raise ValueError(f"Interface.{name} must be ≥ 0, got {getattr(self, name)}")
        for names, n, what in (
            (self.sensor_names, self.n_sensors, "sensor"),
            (self.action_names, self.n_actions, "action"),
        ):
            if names and len(names) != n:
                raise ValueError(f"Interface has {n} {what}s but {len(names)} {what} names")

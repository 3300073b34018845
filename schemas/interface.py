"""A run's interface: what sizes and fields every message of the run must have.

The preprocessing process, which knows the run's task, serves it on the bus (a `becca.interface`
message, see `schemas.messages.RunInterface`), so a process that knows no world (the agent)
learns it there: `Interface.to_wire()` and `Interface.from_wire()` are its plain msgpack form.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .specs import ArraySpec, BoundedArraySpec

__all__ = ["Interface", "agent_inputs"]


def agent_inputs(sensors: np.ndarray, basic: np.ndarray) -> np.ndarray:
    """What the agent reads (the paper's figure 1): the sensors, then the basic features."""
    return np.concatenate((sensors, basic)) if basic.size else sensors


def _spec_to_wire(spec: ArraySpec) -> dict[str, Any]:
    out: dict[str, Any] = {
        "name": spec.name,
        "shape": list(spec.shape),
        "dtype": spec.dtype,
        "allow_nonfinite": spec.allow_nonfinite,
        "labels": list(spec.labels),
    }
    if isinstance(spec, BoundedArraySpec):
        out |= {"minimum": spec.minimum, "maximum": spec.maximum}
    return out


def _spec_from_wire(where: str, obj: Any) -> ArraySpec:
    if not isinstance(obj, dict):
        raise ValueError(f"{where}: expected a spec map, got {type(obj).__name__}")
    shape, labels = obj.get("shape"), obj.get("labels", [])
    if not isinstance(shape, list) or not all(type(d) is int and d >= 0 for d in shape):
        raise ValueError(f"{where}: shape must be a list of sizes, got {shape!r}")
    if not isinstance(labels, list) or not all(isinstance(x, str) for x in labels):
        raise ValueError(f"{where}: labels must be a list of names, got {labels!r}")
    name, dtype = obj.get("name"), obj.get("dtype")
    if not isinstance(name, str) or not isinstance(dtype, str):
        raise ValueError(f"{where}: name and dtype must be text, got {name!r} and {dtype!r}")
    args: dict[str, Any] = {
        "name": name,
        "shape": tuple(shape),
        "dtype": dtype,
        "allow_nonfinite": bool(obj.get("allow_nonfinite", False)),
        "labels": tuple(labels),
    }
    if "minimum" in obj or "maximum" in obj:
        return BoundedArraySpec(
            **args, minimum=float(obj["minimum"]), maximum=float(obj["maximum"])
        )
    return ArraySpec(**args)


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
    idle_action: bool = True
    """Whether a step with no action channel on leaves the world alone (its no-op); False
    where the world then acts by itself (the Gymnasium bridge draws a random action for an
    environment without a no-op, such as CartPole)."""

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

    def to_wire(self) -> dict[str, Any]:
        """The interface as plain msgpack-able values (lists for tuples)."""
        return {
            "n_sensors": self.n_sensors,
            "n_actions": self.n_actions,
            "n_basic": self.n_basic,
            "obs_spec": {k: _spec_to_wire(v) for k, v in self.obs_spec.items()},
            "command_spec": {k: _spec_to_wire(v) for k, v in self.command_spec.items()},
            "sensor_names": list(self.sensor_names),
            "action_names": list(self.action_names),
            "family": self.family,
            "idle_action": self.idle_action,
        }

    @classmethod
    def from_wire(cls, obj: Any) -> Interface:
        """The interface `to_wire()` gave; raises `ValueError` naming what is malformed."""
        if not isinstance(obj, dict):
            raise ValueError(f"interface: expected a map, got {type(obj).__name__}")
        counts = {k: obj.get(k) for k in ("n_sensors", "n_actions", "n_basic")}
        for k, v in counts.items():
            if type(v) is not int:
                raise ValueError(f"interface: {k} must be a whole number, got {v!r}")
        specs = {}
        for which in ("obs_spec", "command_spec"):
            table = obj.get(which)
            if not isinstance(table, dict) or not all(isinstance(k, str) for k in table):
                raise ValueError(f"interface: {which} must be a map of specs, got {table!r}")
            specs[which] = {k: _spec_from_wire(f"{which}.{k}", v) for k, v in table.items()}
        names = {}
        for which in ("sensor_names", "action_names"):
            value = obj.get(which)
            if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
                raise ValueError(f"interface: {which} must be a list of names, got {value!r}")
            names[which] = tuple(value)
        family = obj.get("family")
        if not isinstance(family, str):
            raise ValueError(f"interface: family must be text, got {family!r}")
        idle = obj.get("idle_action")
        if not isinstance(idle, bool):
            raise ValueError(f"interface: idle_action must be true or false, got {idle!r}")
        return cls(**counts, **specs, **names, family=family, idle_action=idle)

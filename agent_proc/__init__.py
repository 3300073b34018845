"""The BECCA agent in plain numpy, its checkpoints, the agent registry and factory, and the agent process; it knows no world."""

from .agent import Agent
from .checkpoint import (
    CheckpointError,
    Interface,
    InterfaceMismatch,
    format_inspection,
    inspect_checkpoint,
)
from .params import AgentParams

__all__ = [
    "Agent",
    "AgentParams",
    "CheckpointError",
    "Interface",
    "InterfaceMismatch",
    "format_inspection",
    "inspect_checkpoint",
]

"""The BECCA agent: feature creator and model-based reinforcement learner, in plain numpy."""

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

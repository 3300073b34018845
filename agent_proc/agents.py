"""Agent registry: names for `--agent`, mapped to lazy `module:Class` entry points."""

from __future__ import annotations

import difflib
import importlib
from typing import Any

from schemas.errors import BeccaError

__all__ = ["AGENTS", "AgentNotFound", "make_agent"]

AGENTS: dict[str, str] = {
    "becca": "agent_proc:Agent",
    "random": "agent_proc.random_agent:RandomAgent",
    "qlearn": "agent_proc.qlearn:QLearner",
}


class AgentNotFound(BeccaError, KeyError):
    """No agent is registered under the requested name."""

    def __str__(self) -> str:
        return str(self.args[0])


def agent_class(name: str) -> Any:
    """The class registered as `name`, suggesting the closest name when it is unknown."""
    try:
        entry = AGENTS[name]
    except KeyError:
        close = difflib.get_close_matches(name, AGENTS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise AgentNotFound(
            f"no agent {name!r}{hint} (known: {', '.join(sorted(AGENTS))})"
        ) from None
    module, cls = entry.split(":")
    return getattr(importlib.import_module(module), cls)


def make_agent(name: str, n_sensors: int, n_actions: int, seed: int | None, **kwargs: Any) -> Any:
    """Builds the agent registered as `name` for the given interface."""
    return agent_class(name)(n_sensors, n_actions, seed=seed, **kwargs)

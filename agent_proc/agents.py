"""Agent registry and the one agent factory: names for `--agent`, mapped to lazy entry points.

`make_agent` builds any registered agent for a run's interface the same way, wherever it runs:
the agent process, the suite, the benchmarks. The agent's inputs are the paper's figure 1: the
sensors, then the preprocessing's basic features (`inputs_of`).
"""

from __future__ import annotations

import difflib
import importlib
from typing import Any

from schemas.errors import BeccaError
from schemas.interface import Interface

__all__ = ["AGENTS", "AgentNotFound", "Stepwise", "agent_class", "inputs_of", "make_agent"]

AGENTS: dict[str, str] = {
    "becca": "agent_proc:Agent",
    "random": "agent_proc.random_agent:RandomAgent",
    "qlearn": "agent_proc.qlearn:QLearner",
}
"""Every agent `--agent` takes, name → `module:Class`. A class is built as
`Class(n_inputs, n_actions, seed=..., sensor_names=..., action_names=..., family=...,
idle_action=..., **params)`
and steps as `.step(inputs, reward) -> actions`; one that can also take the step in three parts
(BECCA's `perceive`, `decide`, `reflect`) lets the agent process start on the sensors before
the reward comes and finish after the action is sent (`Stepwise`)."""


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


def inputs_of(iface: Interface) -> tuple[int, tuple[str, ...]]:
    """How many inputs an agent of this interface reads, and their names.

    The sensors, then the basic features (named `basic_<i>`), as the agent process pairs them.
    """
    n_inputs = iface.n_sensors + iface.n_basic
    names = iface.sensor_names + tuple(f"basic_{i}" for i in range(iface.n_basic))
    return n_inputs, names


def make_agent(name: str, iface: Interface, seed: int | None = None, **params: Any) -> Any:
    """A fresh agent registered as `name` for a run's interface.

    Args:
        name: A key of `AGENTS`.
        iface: The run's interface (the agent reads its sensors, then its basic features).
        seed: Seed of the agent's random generator.
        **params: The agent's parameter overrides.

    Raises:
        AgentNotFound: No agent is registered as `name`.
    """
    n_inputs, names = inputs_of(iface)
    return agent_class(name)(
        n_inputs,
        iface.n_actions,
        seed=seed,
        sensor_names=names or None,
        action_names=iface.action_names or None,
        family=iface.family or None,
        idle_action=iface.idle_action,
        **params,
    )


class Stepwise:
    """Any agent's step in three parts: on the sensors, on the reward, and after the action.

    An agent with `perceive`, `decide` and `reflect` (BECCA's `Agent`) does the work of each;
    for one with `step` alone, `perceive` keeps the inputs and `decide` takes the whole step.
    Either way the three in order are exactly one `step`.
    """

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self._parts = all(hasattr(agent, m) for m in ("perceive", "decide", "reflect"))
        self._inputs: Any = None

    @property
    def reflects(self) -> bool:
        """Whether `reflect` has work to do (an agent of one part learns inside `decide`)."""
        return self._parts

    def perceive(self, inputs: Any) -> None:
        """The step's inputs (sensors, then basic features), before its reward is known."""
        if self._parts:
            self.agent.perceive(inputs)
        else:
            self._inputs = inputs

    def decide(self, reward: float) -> Any:
        """The step's action, given its reward."""
        return self.agent.decide(reward) if self._parts else self.agent.step(self._inputs, reward)

    def reflect(self) -> None:
        """What the step learns once its action is chosen (nothing, for an agent of one part)."""
        if self._parts:
            self.agent.reflect()

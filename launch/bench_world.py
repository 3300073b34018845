"""`becca bench world NAME`: agent steps/s of one world, alone and in a multi-process lockstep run.

Two numbers per world, with the world's camera rendering as in any run: (a) the world alone
in this process, stepped by the random agent's commands (physics, controller and rendering:
the world's own ceiling), and (b) the whole lockstep run over Zenoh (world, preprocessing,
reward and random-agent processes under the supervisor, as `becca run NAME --agent random`),
whose steps/s is what an agent gets. The random agent keeps the agent's own cost out of it.
"""

from __future__ import annotations

import time
from typing import Any

from agent_proc.random_agent import RandomAgent
from world_procs.base import agent_inputs
from world_procs.registry import make

from .launchfile import default_spec
from .supervisor import Supervisor, SupervisorConfig

__all__ = ["bench_world"]


def _alone(name: str, steps: int, seed: int) -> float:
    """Steps/s of the world alone, stepped by random commands (with its sensors computed)."""
    task = make(name)
    pre = task.preprocess
    agent = RandomAgent(pre.n_sensors, pre.n_actions, seed=seed)
    obs = task.world.reset(seed=seed)
    t0 = time.perf_counter()
    for _ in range(steps):
        action = agent.step(agent_inputs(pre.sensors(obs), pre.basic(obs)), task.reward.reward(obs))
        obs = task.world.step(pre.command(action))
    rate = steps / (time.perf_counter() - t0)
    task.world.close()
    return rate


def bench_world(name: str, steps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Measures world `name` alone and in a multi-process lockstep run.

    Args:
        name: Registered task id.
        steps: Agent steps of each measurement.
        seed: Seed of the world and the random agent.

    Returns:
        {"world", "steps", "alone_steps_per_s", "lockstep_steps_per_s", "first_step_s"}.
    """
    alone = _alone(name, steps, seed)
    spec = default_spec(name, "random", steps, seed)
    summary = Supervisor(spec, SupervisorConfig(progress=False, echo_logs=False)).run()
    return {
        "world": name,
        "steps": steps,
        "alone_steps_per_s": round(alone, 1),
        "lockstep_steps_per_s": round(float(summary["steps_per_s"]), 1),
        "first_step_s": summary.get("first_step_s"),
    }

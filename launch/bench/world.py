"""`becca bench world TASK`: agent steps/s of one world, alone and in a multi-process lockstep run.

Two numbers per world, with the world's camera rendering as in any run: (a) the world alone
in this process, stepped by the random agent's commands through the one in-process loop
(physics, controller and rendering: the world's own ceiling), and (b) the whole lockstep run
over Zenoh (world, preprocessing, reward and random-agent processes under the supervisor, as
`becca run TASK --agent random`), whose steps/s is what an agent gets. The random agent keeps
the agent's own cost out of it.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

import tyro

__all__ = ["BenchWorld", "bench_world"]


@dataclass
class BenchWorld:
    """Agent steps/s of one world: alone in-process, and in a multi-process lockstep run.

    Rendering is on as in any run (camera worlds render every step); the random agent acts.
    See launch/bench/world.py.
    """

    task: tyro.conf.Positional[str]
    """Registered task to measure."""
    steps: int = 2000
    """Agent steps of each measurement."""
    seed: int = 0
    """Seed of the world and the random agent."""
    json: bool = False
    """Print the result as one JSON object."""

    def main(self) -> int:
        """Measures and prints; returns the exit code."""
        result = bench_world(self.task, self.steps, self.seed)
        print(json.dumps(result) if self.json else "  ".join(f"{k} {v}" for k, v in result.items()))
        return 0


def _alone(name: str, steps: int, seed: int) -> float:
    """Steps/s of the world alone, stepped by random commands (with its sensors computed)."""
    from agent_proc.agents import make_agent
    from world_procs.inprocess import run_inprocess
    from world_procs.registry import make

    with make(name) as task:
        task.world  # noqa: B018 - made before the clock starts
        agent = make_agent("random", task.interface(), seed=seed)
        t0 = time.perf_counter()
        run_inprocess(task, agent, steps, seed=seed)
        return steps / (time.perf_counter() - t0)


def bench_world(name: str, steps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Measures the world of task `name` alone and in a multi-process lockstep run.

    Args:
        name: Registered task id.
        steps: Agent steps of each measurement.
        seed: Seed of the world and the random agent.

    Returns:
        {"task", "steps", "alone_steps_per_s", "lockstep_steps_per_s", "first_step_s"}.
    """
    from ..launchfile import default_spec
    from ..supervisor import Supervisor, SupervisorConfig

    alone = _alone(name, steps, seed)
    spec = default_spec(name, "random", steps, seed)
    summary = Supervisor(spec, SupervisorConfig(progress=False, echo_logs=False)).run()
    return {
        "task": name,
        "steps": steps,
        "alone_steps_per_s": round(alone, 1),
        "lockstep_steps_per_s": round(float(summary["steps_per_s"]), 1),
        "first_step_s": summary.get("first_step_s"),
    }

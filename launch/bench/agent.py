"""`becca bench agent`: the agent's speed, learning and memory flatness, without any transport.

`bench_agent()` runs the agent on grid1d and on a 25-sensor image-like world through
`world_procs.inprocess.run_inprocess`, and reports steps per second, the last-quarter mean
reward (mean reward per step over the last quarter of each run, averaged over seeds), the
agent's array memory at two points of one long run, and optionally what the reactive and
deliberative paths each contribute. `becca bench agent` prints its table.

The 25-sensor world is grid1d seen through pixels: the same ring, moves and rewards, but the
agent sees a 25-pixel window of a fixed smooth 1-D image instead of a one-hot position, so it
has to build features before its model can tell positions apart. Any `Task` factory with the
same shape can replace it (`image_task=`) once the suite has its own image world.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .host import describe, format_host, reference_speed

if TYPE_CHECKING:
    from world_procs.base import Task

__all__ = ["BenchAgent", "bench_agent", "format_bench", "make_strip_task", "agent_memory_bytes"]

STRIP_PIXELS = 25
"""Sensors of the image-like world: a 25-pixel window."""
STRIP_IMAGE_LENGTH = 36
"""Pixels around the ring image; each of the 9 positions shifts the window by 4 pixels."""
STRIP_IMAGE_SEED = 2012
"""Fixed seed of the image, so every run sees the same world."""
LEARNING_SEEDS = 5
"""Seeds averaged for the learning score (the issue's protocol)."""
LEARNING_STEPS = 30_000
"""Steps per learning run (the issue's protocol)."""
MEMORY_STEPS = (100_000, 1_000_000)
"""Points of the long run at which the agent's memory is compared."""
MEMORY_CHUNK = 50_000
"""Steps per call of the long run: a call returns its rewards, 8 bytes a step, and all 900,000
at once added 6 MiB to the peak RSS that the agent did not hold."""


@dataclass
class BenchAgent:
    """In-process agent speed, learning over seeds, and memory flatness on long runs."""

    seeds: int = LEARNING_SEEDS
    """Seeds averaged per learning score."""
    steps: int = LEARNING_STEPS
    """Steps per learning run."""
    memory: bool = True
    """Measure memory at step 100,000 and 1,000,000 of one long run (takes minutes)."""
    modes: bool = True
    """Also score grid1d with reactive and deliberative selection switched on and off."""

    def main(self) -> int:
        """Runs the benchmark and prints its table; returns the exit code."""
        bench_agent(
            seeds=self.seeds,
            steps=self.steps,
            memory_steps=MEMORY_STEPS if self.memory else None,
            compare_modes=self.modes,
        )
        return 0


def make_strip_task() -> Task:
    """grid1d's ring and rewards, seen as a 25-pixel window of a smooth fixed image."""
    from world_procs.base import Task
    from world_procs.lattice.grid1d import Grid1DPreprocess, Grid1DReward, Grid1DWorld

    rng = np.random.default_rng(STRIP_IMAGE_SEED)
    angle = 2 * np.pi * np.arange(STRIP_IMAGE_LENGTH) / STRIP_IMAGE_LENGTH
    image = sum(
        rng.uniform(0.2, 1.0) * np.sin(k * angle + rng.uniform(0, 2 * np.pi)) for k in (1, 2, 3, 5)
    )
    image = (image - image.min()) / (image.max() - image.min())
    step = STRIP_IMAGE_LENGTH // 9

    class StripPreprocess(Grid1DPreprocess):
        """A window of the image at the position: 25 pixel brightnesses in [0, 1]."""

        sensor_names = tuple(f"pixel_{i}" for i in range(STRIP_PIXELS))

        def sensors(self, obs: dict[str, np.ndarray]) -> np.ndarray:
            """The window starting at 4 x position, wrapping around the ring."""
            start = step * int(obs["position"][0])
            return image[(start + np.arange(STRIP_PIXELS)) % STRIP_IMAGE_LENGTH]

    return Task("strip25", Grid1DWorld(), StripPreprocess(), Grid1DReward())


def _grid_task() -> Task:
    import world_procs

    return world_procs.make("grid1d")


def _becca(task: Task, seed: int, params: dict[str, Any]) -> Any:
    """The BECCA agent for `task`, built by the one agent factory."""
    from agent_proc.agents import make_agent

    return make_agent("becca", task.interface(), seed=seed, **params)


def agent_memory_bytes(agent: Any) -> int:
    """Bytes held by every numpy array inside the agent's parts (its whole learned state)."""
    seen: set[int] = set()
    total = 0

    def visit(obj: Any, depth: int) -> None:
        nonlocal total
        if id(obj) in seen or depth > 4:
            return
        seen.add(id(obj))
        if isinstance(obj, np.ndarray):
            total += obj.nbytes
        elif isinstance(obj, list | tuple):
            for item in obj:
                visit(item, depth + 1)
        elif hasattr(obj, "__dict__") and type(obj).__module__.startswith("agent_proc"):
            for item in vars(obj).values():
                visit(item, depth + 1)

    visit(agent, 0)
    return total


def _learning(
    make_task: Callable[[], Task], seeds: int, steps: int, params: dict[str, Any]
) -> dict[str, Any]:
    """Runs `seeds` fresh agents for `steps` steps; returns speed and last-quarter rewards."""
    scores, rates = [], []
    for seed in range(seeds):
        from world_procs.inprocess import run_inprocess

        task = make_task()
        agent = _becca(task, seed, params)
        start = time.perf_counter()
        rewards = run_inprocess(task, agent, steps, seed=seed)
        rates.append(steps / (time.perf_counter() - start))
        scores.append(float(rewards[-(steps // 4) :].mean()))
    return {
        "steps_per_s": float(np.mean(rates)),
        "last_quarter_reward": float(np.mean(scores)),
        "per_seed": scores,
    }


def _memory(steps: Sequence[int], params: dict[str, Any]) -> dict[str, Any]:
    """One long grid1d run; the agent's array bytes and RSS at each of `steps`."""
    import resource

    from world_procs.inprocess import run_inprocess

    task = _grid_task()
    agent = _becca(task, 0, params)
    points, done = {}, 0
    start = time.perf_counter()
    for target in sorted(steps):
        while done < target:  # in chunks, so the rewards returned do not raise the peak RSS
            chunk = min(MEMORY_CHUNK, target - done)
            run_inprocess(task, agent, chunk, seed=done)
            done += chunk
        points[target] = {
            "array_bytes": agent_memory_bytes(agent),
            "max_rss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
            "model_entries": agent.model.size,
            "features": agent.features.n_inputs - agent.n_base,
        }
    first, last = points[min(steps)], points[max(steps)]
    return {
        "points": points,
        "growth": last["array_bytes"] / first["array_bytes"] - 1.0,
        "rss_growth": last["max_rss_kib"] / first["max_rss_kib"] - 1.0,
        "steps_per_s": done / (time.perf_counter() - start),
    }


MODES = {
    "reactive + deliberative": {"reaction": True, "deliberation": True},
    "deliberative only": {"reaction": False, "deliberation": True},
    "reactive only": {"reaction": True, "deliberation": False},
    "exploration only": {"reaction": False, "deliberation": False},
}
"""Action-selection variants compared on grid1d."""


def bench_agent(
    seeds: int = LEARNING_SEEDS,
    steps: int = LEARNING_STEPS,
    memory_steps: Sequence[int] | None = MEMORY_STEPS,
    compare_modes: bool = True,
    image_task: Callable[[], Task] | None = make_strip_task,
    verbose: bool = True,
    **params: Any,
) -> dict[str, Any]:
    """Benchmarks the agent in-process and returns (and prints) the numbers.

    Args:
        seeds: Seeds averaged per learning score.
        steps: Steps per learning run.
        memory_steps: Steps of one long run at which memory is measured (None skips it).
        compare_modes: Also score grid1d with reaction and deliberation switched on and off.
        image_task: Factory of the 25-sensor world (None skips it).
        verbose: Print the table.
        **params: Agent parameter overrides for every run.

    Returns:
        {"grid1d": ..., "image": ..., "memory": ..., "modes": ...} with steps/s and scores,
        and "host": the host and its reference speed before the runs (`after`: after them).
    """
    host = describe()
    results: dict[str, Any] = {"seeds": seeds, "steps": steps, "params": params}
    results["grid1d"] = _learning(_grid_task, seeds, steps, params)
    if image_task is not None:
        results["image"] = _learning(image_task, seeds, steps, params)
    if compare_modes:
        results["modes"] = {
            name: _learning(_grid_task, seeds, steps, {**params, **extra})
            for name, extra in MODES.items()
        }
    if memory_steps:
        results["memory"] = _memory(memory_steps, params)
    results["host"] = {**host, "after": reference_speed()}
    if verbose:
        print(format_bench(results))
    return results


def format_bench(results: dict[str, Any]) -> str:
    """Renders `bench_agent`'s results as a table."""
    seeds, steps = results["seeds"], results["steps"]
    lines = [
        f"agent benchmark: {seeds} seeds x {steps:,} steps, in-process",
        f"{'run':<34}{'steps/s':>10}{'last-quarter reward':>22}",
    ]

    def row(name: str, r: dict[str, Any]) -> str:
        return f"{name:<34}{r['steps_per_s']:>10,.0f}{r['last_quarter_reward']:>22.3f}"

    lines.append(row("grid1d", results["grid1d"]))
    if "image" in results:
        lines.append(row("25-sensor image strip", results["image"]))
    for name, r in results.get("modes", {}).items():
        lines.append(row(f"grid1d, {name}", r))
    if "memory" in results:
        mem = results["memory"]
        for step, point in mem["points"].items():
            lines.append(
                f"memory at step {step:>9,}: {point['array_bytes'] / 2**20:7.2f} MiB arrays, "
                f"{point['max_rss_kib'] / 1024:7.1f} MiB max RSS, "
                f"{point['model_entries']:,} entries, {point['features']} features"
            )
        lines.append(
            f"array memory growth: {100 * mem['growth']:+.1f}%, peak RSS growth: "
            f"{100 * mem['rss_growth']:+.1f}% "
            f"({mem['steps_per_s']:,.0f} steps/s on the long run)"
        )
    if "host" in results:
        lines.append(format_host(results["host"]))
    return "\n".join(lines)

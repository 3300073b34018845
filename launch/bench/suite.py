"""`becca bench suite`: every reward task with the BECCA agent, the random agent and the oracle.

The paper measures an agent by how many tasks it does adequately. For each task this runs the
BECCA agent (`agent_proc.Agent`), the chance baseline (`agent_proc.random_agent.RandomAgent`)
and the task's oracle (`Task.oracle`, a policy that knows the rules) for the same number of
steps and seeds, and reports:

- score: mean reward per step over the last quarter of the run, averaged over seeds;
- normalised = (agent - random) / (oracle - random): 0 is chance, 1 is the oracle;
- adequate: normalised >= `ADEQUATE` (0.5);
- breadth: adequate tasks / tasks run (a task without an oracle, or whose runs failed, has no
  normalised score and counts as not adequate).

Every run is one job of a process pool with one worker per core. With `in_process=True` a job
steps task and agent in one process (the one loop, `world_procs.inprocess.rollout`, with the
agent from the one factory, `agent_proc.agents.make_agent`, as the agent process builds it).
Otherwise the
BECCA and random jobs run over the bus like `becca run` (world, preprocess, reward and agent
processes under the supervisor), and the score is the reward process's own
ledger. The learning curves of a bus run come from the in-process reference loop of the same
task, agent and seed, and the job checks that the two give the same reward sequence (the reward
process's sha256 digest), so a bus run that drifts from its reference is flagged. The oracle
always runs in-process: it reads the world's raw observation, which only the world, preprocess
and reward processes receive on the bus, so it is not an agent process (not in
`agent_proc.agents.AGENTS`).

Outputs under `out`: `suite.json` (the table, per-seed scores, bus checks, timings),
`suite.md` (the table as Markdown) and `curves.png` (mean reward per 1,000-step block, per task
and agent).
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing
import os
import struct
import sys
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ADEQUATE",
    "BenchSuite",
    "AGENT_NAMES",
    "BLOCK_STEPS",
    "Job",
    "bench_suite",
    "block_means",
    "reward_digest",
    "format_table",
    "last_quarter",
    "run_job",
]

ADEQUATE = 0.5
"""Normalised score at or above which a task counts as done adequately (the issue's bar)."""
AGENT_NAMES = ("becca", "random", "oracle")
"""The three policies run on every task: the agent, chance, and the rule-knowing best."""
BLOCK_STEPS = 1000
"""Steps per point of a learning curve."""


@dataclass(frozen=True)
class Job:
    """One run of the suite."""

    task: str
    """Registered task id."""
    agent: str
    """becca, random or oracle."""
    seed: int
    """Seed of the world and the agent."""
    steps: int
    """Steps to run."""
    bus: bool
    """Run over the bus (processes under a supervisor) rather than in one process."""
    block_steps: int = BLOCK_STEPS
    """Steps per point of the learning curve."""


@dataclass
class BenchSuite:
    """Every reward task with the BECCA agent, the random agent and the oracle; the breadth score.

    Prints the table (agent, random and oracle scores, normalised score, adequate) and writes
    suite.json, suite.md and curves.png under --out. See launch/bench/suite.py.
    """

    steps: int = 30_000
    """Steps per run."""
    seeds: int = 1
    """Seeds per task and agent."""
    tasks: tuple[str, ...] = ()
    """Tasks to run (default: every registered task)."""
    in_process: bool = False
    """Run without the bus (fast); by default the BECCA and random runs go over the bus."""
    out: Path = Path("runs/suite")
    """Folder for suite.json, suite.md and curves.png."""

    def main(self) -> int:
        """Runs the suite; returns 1 if any run failed."""
        result = bench_suite(self.steps, self.seeds, self.tasks, self.in_process, self.out)
        return 1 if result["failures"] else 0


def last_quarter(rewards: np.ndarray) -> float:
    """The score: mean reward per step over the last quarter (as the reward process computes it)."""
    n = max(1, len(rewards) // 4)
    return float(np.mean(rewards[-n:]))


def block_means(rewards: np.ndarray, block: int = BLOCK_STEPS) -> list[float]:
    """Mean reward of each block of `block` steps (the last block may be shorter)."""
    return [float(np.mean(rewards[i : i + block])) for i in range(0, len(rewards), block)]


def reward_digest(rewards: np.ndarray) -> str:
    """sha256 of the reward sequence, byte for byte as the reward process computes it."""
    h = hashlib.sha256()
    for value in rewards:
        h.update(struct.pack("<d", float(value)))
    return h.hexdigest()


def _inprocess_rewards(job: Job) -> np.ndarray:
    """The job's rewards from the in-process reference loop."""
    from agent_proc.agents import make_agent
    from world_procs.inprocess import oracle_policy, rollout, run_inprocess
    from world_procs.registry import make, oracle_for

    with make(job.task) as task:
        task.world  # noqa: B018 - made first: the other parts then read its own spaces
        if job.agent == "oracle":
            oracle = oracle_for(job.task, task)
            if oracle is None:
                raise ValueError(f"task {job.task!r} has no oracle")
            return rollout(task, job.steps, job.seed, act=oracle_policy(oracle))
        # built as the agent process builds it, so the runs match
        agent = make_agent(job.agent, task.interface(), seed=job.seed)
        return run_inprocess(task, agent, job.steps, seed=job.seed)


def _bus_run(job: Job) -> dict[str, Any]:
    """Runs the job over the bus; returns the supervisor's summary."""
    from ..launchfile import default_spec
    from ..supervisor import Supervisor, SupervisorConfig

    spec = default_spec(job.task, job.agent, job.steps, job.seed)
    return Supervisor(spec, SupervisorConfig(progress=False, echo_logs=False)).run()


def run_job(job: Job) -> dict[str, Any]:
    """Runs one job; never raises: a failure comes back as `error` with its traceback.

    Returns:
        {"job", "score", "curve", "wall_s", "bus" (None in-process), "error" (None if fine)}.
    """
    t0 = time.perf_counter()
    out: dict[str, Any] = {"job": asdict(job), "score": None, "curve": None, "bus": None}
    try:
        rewards = _inprocess_rewards(job)
        out["curve"] = block_means(rewards, job.block_steps)
        out["score"] = last_quarter(rewards)
        if job.bus and job.agent != "oracle":
            summary = _bus_run(job)
            same = summary.get("reward_digest") == reward_digest(rewards)
            out["bus"] = {
                "run": summary["run"],
                "score": summary["score"],
                "steps_per_s": summary["steps_per_s"],
                "wall_s": summary["wall_s"],
                "matches_inprocess": same,
            }
            out["score"] = summary["score"]  # the bus run's own ledger is the result
        out["error"] = None
    except Exception as e:  # forwarded to the parent, which reports it and goes on
        out["error"] = {
            "type": type(e).__name__,
            "message": str(e),
            "traceback": traceback.format_exc(),
        }
    out["wall_s"] = round(time.perf_counter() - t0, 3)
    return out


def _aggregate(tasks: Sequence[str], results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per task: mean scores over seeds, normalised score, adequacy, mean curves."""
    rows = []
    for task in tasks:
        row: dict[str, Any] = {"task": task}
        for agent in AGENT_NAMES:
            mine = [r for r in results if r["job"]["task"] == task and r["job"]["agent"] == agent]
            ok = [r for r in mine if r["error"] is None and r["score"] is not None]
            row[agent] = (
                float(np.mean([r["score"] for r in ok])) if ok and len(ok) == len(mine) else None
            )
            row[f"{agent}_per_seed"] = [
                r["score"] for r in sorted(mine, key=lambda r: r["job"]["seed"])
            ]
            row[f"{agent}_curve"] = (
                np.mean([r["curve"] for r in ok], axis=0).tolist() if ok else None
            )
            row[f"{agent}_errors"] = [r["error"]["message"] for r in mine if r["error"]]
            bus = [r["bus"] for r in mine if r["bus"] is not None]
            if bus:
                row[f"{agent}_bus_matches_inprocess"] = all(b["matches_inprocess"] for b in bus)
        a, rnd, orc = row["becca"], row["random"], row["oracle"]
        if a is None or rnd is None or orc is None or orc - rnd <= 1e-9:
            row["normalised"] = None
        else:
            row["normalised"] = (a - rnd) / (orc - rnd)
        row["adequate"] = row["normalised"] is not None and row["normalised"] >= ADEQUATE
        rows.append(row)
    return rows


def _fmt(x: float | None, spec: str = "+.3f") -> str:
    return "n/a" if x is None else format(x, spec)


def format_table(result: dict[str, Any], markdown: bool = False) -> str:
    """The suite's table and breadth score, as plain text or Markdown."""
    head = ("task", "agent", "random", "oracle", "normalised", "adequate")
    lines = []
    mode = "in-process" if result["in_process"] else "over the bus (oracle in-process)"
    title = (
        f"BECCA suite: {result['steps']:,} steps x {result['seeds']} seed(s), {mode}; "
        f"score = mean reward per step over the last quarter"
    )
    rows = [
        (
            r["task"],
            _fmt(r["becca"]),
            _fmt(r["random"]),
            _fmt(r["oracle"]),
            _fmt(r["normalised"], ".2f"),
            "yes" if r["adequate"] else "no",
        )
        for r in result["rows"]
    ]
    b = result["breadth"]
    breadth = (
        f"breadth score: {b['adequate']}/{b['total']} tasks adequate (normalised >= {ADEQUATE})"
    )
    if markdown:
        lines += [f"# {title}", "", "| " + " | ".join(head) + " |"]
        lines.append("|" + "|".join(["---"] + ["---:"] * 4 + [":---:"]) + "|")
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        lines += ["", f"**{breadth}**"]
    else:
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        lines += [
            title,
            "  ".join(
                h.rjust(w) if i else h.ljust(w)
                for i, (h, w) in enumerate(zip(head, widths, strict=True))
            ),
        ]
        lines += [
            "  ".join(
                c.rjust(w) if i else c.ljust(w)
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
            for r in rows
        ]
        lines.append(breadth)
    notes = []
    for r in result["rows"]:
        for agent in AGENT_NAMES:
            for msg in r[f"{agent}_errors"]:
                notes.append(f"{r['task']}/{agent} failed: {msg}")
            if r.get(f"{agent}_bus_matches_inprocess") is False:
                notes.append(
                    f"{r['task']}/{agent}: the bus run's rewards differ from the in-process "
                    f"reference (curve shown is the reference's)"
                )
    if notes:
        lines += ([""] if markdown else []) + [("- " if markdown else "note: ") + n for n in notes]
    return "\n".join(lines)


def plot_curves(result: dict[str, Any], path: Path) -> None:
    """Writes a PNG with one panel per task: mean reward per block for each agent."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    ncols = min(4, max(1, len(rows)))
    nrows = math.ceil(len(rows) / ncols) or 1
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4 * ncols, 3 * nrows), squeeze=False, sharex=True
    )
    block = result["block_steps"]
    colours = {"becca": "tab:blue", "random": "tab:gray", "oracle": "tab:green"}
    for ax, row in zip(axes.flat, rows, strict=False):
        for agent in AGENT_NAMES:
            curve = row[f"{agent}_curve"]
            if curve:
                x = (np.arange(len(curve)) + 1) * block / 1000
                ax.plot(
                    x,
                    curve,
                    label=agent,
                    color=colours[agent],
                    marker="." if len(curve) < 5 else None,
                )
        norm = row["normalised"]
        ax.set_title(f"{row['task']} (normalised {_fmt(norm, '.2f')})", fontsize=10)
        ax.set_ylim(-1.05, 1.05)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(rows) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("steps (thousands)")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"mean reward per {block:,} steps")
    axes.flat[0].legend(fontsize=8, loc="lower right")
    b = result["breadth"]
    fig.suptitle(f"BECCA suite: breadth {b['adequate']}/{b['total']}", fontsize=12)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def bench_suite(
    steps: int = 30_000,
    seeds: int = 1,
    tasks: Sequence[str] = (),
    in_process: bool = False,
    out: Path = Path("runs/suite"),
    workers: int | None = None,
    block_steps: int = BLOCK_STEPS,
    progress: bool = True,
    verbose: bool = True,
) -> dict[str, Any]:
    """Runs the suite and writes `suite.json`, `suite.md` and `curves.png` under `out`.

    Args:
        steps: Steps per run.
        seeds: Seeds per task and agent (seeds 0 .. seeds - 1).
        tasks: Task ids to run (any `gym:<EnvId>` too); empty: every registered task, which
            includes the Gymnasium set `world_procs.registry.GYM_SUITE`.
        in_process: Run every job in one process, without the bus.
        out: Folder for the outputs (created).
        workers: Worker processes (default: one per core).
        block_steps: Steps per point of the learning curves.
        progress: Show a progress bar (jobs done) on stderr.
        verbose: Print the table.

    Returns:
        The result written to `suite.json`: settings, rows, breadth, jobs, paths.

    Raises:
        TaskNotFound: For an unknown task id (before anything runs).
        ValueError: For a non-positive step or seed count.
    """
    from world_procs.registry import names, spec

    if steps < 1 or seeds < 1:
        raise ValueError(f"bench_suite: steps and seeds must be >= 1, got {steps=} and {seeds=}")
    tasks = tuple(tasks) or tuple(names())
    for w in tasks:
        spec(w)  # unknown ids fail here, with a suggestion, before any job starts
    jobs = [
        Job(w, a, s, steps, not in_process, block_steps)
        for a in AGENT_NAMES  # BECCA jobs first: they are the longest
        for w in tasks
        for s in range(seeds)
    ]
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []
    from tqdm import tqdm

    bar = tqdm(
        total=len(jobs), unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    ctx = multiprocessing.get_context("spawn")  # no inherited threads or sessions in workers
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
        futures = {pool.submit(run_job, job): job for job in jobs}
        for fut in as_completed(futures):
            r = fut.result()
            results.append(r)
            j = r["job"]
            bar.set_postfix_str(f"{j['task']}/{j['agent']} {_fmt(r['score'])}", refresh=False)
            bar.update(1)
    bar.close()
    rows = _aggregate(tasks, results)
    result: dict[str, Any] = {
        "steps": steps,
        "seeds": seeds,
        "in_process": in_process,
        "block_steps": block_steps,
        "workers": workers,
        "adequate_threshold": ADEQUATE,
        "rows": rows,
        "breadth": {
            "adequate": sum(r["adequate"] for r in rows),
            "total": len(rows),
            "score": sum(r["adequate"] for r in rows) / len(rows),
        },
        "failures": sum(1 for r in results if r["error"] is not None),
        "wall_s": round(time.perf_counter() - t0, 1),
        "jobs": sorted(
            ({k: v for k, v in r.items() if k != "curve"} for r in results),
            key=lambda r: (r["job"]["task"], r["job"]["agent"], r["job"]["seed"]),
        ),
    }
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "suite.json", "markdown": out / "suite.md", "png": out / "curves.png"}
    result["paths"] = {k: str(v) for k, v in paths.items()}
    paths["json"].write_text(json.dumps(result, indent=2) + "\n")
    paths["markdown"].write_text(format_table(result, markdown=True) + "\n")
    plot_curves(result, paths["png"])
    if verbose:
        print(format_table(result))
        print(
            f"({result['wall_s']:.0f} s on {workers} workers; wrote {', '.join(result['paths'].values())})"
        )
    return result

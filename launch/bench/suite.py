"""`becca bench suite`: every reward task, scored against the best policy that needs no learning.

The paper measures an agent by how many tasks it does adequately. For each task this runs, for
the same number of steps and seeds:

- the learners: BECCA (`agent_proc.Agent`) and the textbook tabular Q-learner
  (`agent_proc.qlearn.QLearner`, `--agent qlearn`), built by the one agent factory;
- the trivial policies: the uniformly random agent, every action channel held on for the whole
  run (`hold:<channel>`) and never acting (`idle`);
- the task's oracle (`Task.oracle`, a policy that knows the rules).

Scores, the floor and the normalised scores are `suite_scores`' (score = mean reward per step
over the last quarter, averaged over seeds; floor = the best trivial policy; normalised =
(score - floor) / (oracle - floor); adequate: normalised >= 0.5); each run also counts its
task's events over the last quarter (`RewardCalc.events`: goals, falls, deliveries...). The
table and curves are `suite_report`'s.

Every run is one job of a process pool with one worker per core, stepped by the one loop
(`world_procs.inprocess.rollout`); with `ray` every run is a Ray task instead, on a cluster or
a local one (`suite_ray`), and the results are merged the same way, so suite.json's scores are
the same to the byte. A task may be any `gym:` id, with `gymnasium.make`'s arguments in it
(`gym:FrozenLake-v1(map_name='8x8',is_slippery=False)`), which the rows and runs carry in its
canonical spelling. Unless `in_process`, the learners' and the random agent's
jobs also run over the bus like `becca run` (world, preprocess, reward and agent processes under
the supervisor): their score is the reward process's own ledger, their curve and events come
from the in-process reference run of the same task, agent and seed, and the job checks that the
two gave the same reward sequence (the reward process's sha256 digest). The oracle and the
held and idle policies run in-process: they are not agent processes. The trivial policies do
not depend on the agent, so `floor_from` can take their runs from an earlier `suite.json` of the
same steps, seeds and block size instead of running them again, and `reuse` qlearn's and the
oracle's too.

Outputs under `out`: `suite.json` (settings, the table's rows with every policy's per-seed
scores, curves and events, the bus checks, timings), `suite.md` (the table) and `curves.png`
(normalised reward per 1,000-step block, per task).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import struct
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType
from typing import Annotated, Any

import numpy as np
import tyro

from schemas.errors import BeccaError

from .suite_report import format_table, plot_curves
from .suite_scores import (
    ADEQUATE,
    HOLD,
    IDLE,
    LEARNERS,
    aggregate,
    breadth,
    is_trivial,
    trivial_policies,
)

__all__ = [
    "ADEQUATE",
    "BLOCK_STEPS",
    "BUS_POLICIES",
    "BenchSuite",
    "Job",
    "bench_suite",
    "block_means",
    "format_table",
    "last_quarter",
    "reward_digest",
    "run_job",
]

BLOCK_STEPS = 1000
"""Steps per point of a learning curve."""
BUS_POLICIES = (*LEARNERS, "random")
"""The policies that are agents (`agent_proc.agents.AGENTS`), run over the bus unless in-process."""


@dataclass(frozen=True)
class Job:
    """One run of the suite."""

    task: str
    """Registered task id."""
    policy: str
    """An agent (becca, qlearn, random), the oracle, idle or hold:<channel>."""
    seed: int
    """Seed of the world and the agent."""
    steps: int
    """Steps to run."""
    bus: bool
    """Run over the bus (processes under a supervisor) as well as in one process."""
    block_steps: int = BLOCK_STEPS
    """Steps per point of the learning curve."""


@dataclass
class BenchSuite:
    """Every reward task with BECCA, qlearn, the trivial policies and the oracle; the breadth.

    Prints the table (scores, the floor, normalised scores, adequate, events) and writes
    suite.json, suite.md and curves.png under --out. See launch/bench/suite.py.
    """

    steps: int = 30_000
    """Steps per run."""
    seeds: int = 1
    """Seeds per task and policy (seeds 0 .. seeds - 1)."""
    tasks: tuple[str, ...] = ()
    """Tasks to run (default: every registered task); any gym: id too, with gymnasium.make's
    arguments in it, quoted for the shell: 'gym:FrozenLake-v1(map_name="8x8",is_slippery=False)'
    'gym:minigrid:MiniGrid-Empty-5x5-v0'."""
    ray: Annotated[tuple[str, ...] | None, tyro.conf.arg(metavar="[ADDRESS]")] = None
    """Run every (task, policy, seed) as a Ray task (needs the ray extra): --ray alone on a local
    Ray cluster started here (or RAY_ADDRESS), --ray auto on the cluster this machine is a node
    of, --ray HEAD:6379 on that one. Every node needs becca and the tasks' packages installed."""
    in_process: bool = False
    """Run without the bus (fast); by default the agents' runs also go over the bus."""
    out: Path = Path("runs/suite")
    """Folder for suite.json, suite.md and curves.png."""
    floor_from: Path | None = None
    """Take the trivial policies' runs (random, idle, every hold) from this earlier suite.json
    (same steps, seeds and block size) instead of running them again."""
    reuse: tuple[str, ...] = ()
    """Further policies to take from --floor-from (qlearn, oracle): none depends on BECCA, so
    after a change to BECCA only its own runs need to run again."""

    def main(self) -> int:
        """Runs the suite; returns 1 if any run failed."""
        if self.ray is not None and len(self.ray) > 1:
            raise BeccaError(f"--ray takes at most one address, got {list(self.ray)}")
        result = bench_suite(
            self.steps,
            self.seeds,
            self.tasks,
            self.in_process,
            self.out,
            floor_from=self.floor_from,
            reuse=self.reuse,
            ray=self.ray is not None,
            ray_address=self.ray[0] if self.ray else None,
        )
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


def _held(channel: int | None, n_actions: int) -> Any:
    """The loop's policy that holds one action channel on (None: no channel, idle)."""
    action = np.zeros(n_actions)
    if channel is not None:
        action[channel] = 1.0
    return lambda obs, inputs, reward: action.copy()


def _inprocess_run(job: Job) -> tuple[np.ndarray, dict[str, int]]:
    """The job's rewards from the in-process reference loop, and its last quarter's events."""
    from agent_proc.agents import make_agent
    from world_procs.inprocess import Step, oracle_policy, rollout
    from world_procs.registry import make, oracle_for

    with make(job.task) as task:
        task.world  # noqa: B018 - made first: the other parts then read its own spaces
        calc = task.reward
        counts = np.zeros(len(calc.event_names), dtype=np.int64)
        first_counted = job.steps - max(1, job.steps // 4)

        def count(step: Step) -> None:
            if step.k >= first_counted and counts.size:
                counts[:] += np.asarray(calc.events(step.obs), dtype=np.int64)

        iface = task.interface()
        agent, act = None, None
        if job.policy == "oracle":
            oracle = oracle_for(job.task, task)
            if oracle is None:
                raise ValueError(f"task {job.task!r} has no oracle")
            act = oracle_policy(oracle)
        elif job.policy == IDLE:
            act = _held(None, iface.n_actions)
        elif job.policy.startswith(HOLD):
            act = _held(int(job.policy[len(HOLD) :]), iface.n_actions)
        else:  # an agent, built as the agent process builds it, so the runs match
            agent = make_agent(job.policy, iface, seed=job.seed)
        rewards = rollout(task, job.steps, job.seed, agent=agent, act=act, on_step=count)
        return rewards, dict(zip(calc.event_names, counts.tolist(), strict=True))


def _bus_run(job: Job) -> dict[str, Any]:
    """Runs the job over the bus; returns the supervisor's summary."""
    from ..launchfile import default_spec
    from ..supervisor import Supervisor, SupervisorConfig

    spec = default_spec(job.task, job.policy, job.steps, job.seed)
    return Supervisor(spec, SupervisorConfig(progress=False, echo_logs=False)).run()


def run_job(job: Job) -> dict[str, Any]:
    """Runs one job; never raises: a failure comes back as `error` with its traceback.

    Returns:
        {"job", "score", "curve", "events", "wall_s", "bus" (None in-process), "error"}.
    """
    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "job": asdict(job),
        "score": None,
        "curve": None,
        "events": {},
        "bus": None,
    }
    try:
        rewards, events = _inprocess_run(job)
        out["curve"] = block_means(rewards, job.block_steps)
        out["score"] = last_quarter(rewards)
        out["events"] = events
        if job.bus and job.policy in BUS_POLICIES:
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


class LocalPool:
    """The suite's runs on this machine: a process pool, one worker per core by default."""

    def __init__(self, workers: int, jobs: int) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(
            max_workers=max(1, min(workers, jobs)),
            mp_context=multiprocessing.get_context("spawn"),  # no inherited threads or sessions
        )

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._pool.shutdown(cancel_futures=True)

    def info(self) -> None:
        """No cluster to record."""
        return None

    def results(
        self, run: Callable[[Job], dict[str, Any]], jobs: Sequence[Job]
    ) -> Iterator[dict[str, Any]]:
        """`run(job)` of every job, in the order they finish."""
        for fut in as_completed([self._pool.submit(run, job) for job in jobs]):
            yield fut.result()


def _reused_runs(
    path: Path, steps: int, seeds: int, block_steps: int, reuse: Sequence[str] = ()
) -> list[dict[str, Any]]:
    """The trivial policies' runs, and those of the `reuse` policies, of an earlier suite.json.

    Raises:
        ValueError: The file's steps, seeds or block size differ.
    """
    earlier = json.loads(Path(path).read_text())
    settings = (earlier.get("steps"), earlier.get("seeds"), earlier.get("block_steps"))
    if settings != (steps, seeds, block_steps):
        raise ValueError(
            f"bench_suite: {path} was run with steps, seeds, block size {settings}, not "
            f"{(steps, seeds, block_steps)}: its floor does not apply"
        )
    return [
        r
        for r in earlier.get("runs", [])
        if is_trivial(r["job"]["policy"]) or r["job"]["policy"] in reuse
    ]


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
    floor_from: Path | None = None,
    reuse: Sequence[str] = (),
    ray: bool = False,
    ray_address: str | None = None,
) -> dict[str, Any]:
    """Runs the suite and writes `suite.json`, `suite.md` and `curves.png` under `out`.

    Args:
        steps: Steps per run.
        seeds: Seeds per task and policy (seeds 0 .. seeds - 1).
        tasks: Task ids to run (any `gym:<EnvId>` too); empty: every registered task, which
            includes the Gymnasium set `world_procs.registry.GYM_SUITE`.
        in_process: Run every job in one process, without the bus.
        out: Folder for the outputs (created).
        workers: Worker processes (default: one per core).
        block_steps: Steps per point of the learning curves.
        progress: Show a progress bar (jobs done) on stderr.
        verbose: Print the table.
        floor_from: An earlier suite.json whose trivial policies' runs are reused.
        reuse: Further policies whose runs are taken from `floor_from` (not "becca").
        ray: Run every job as a Ray task (`suite_ray`) instead of in the local pool.
        ray_address: The Ray cluster's address (None: a local cluster, or `RAY_ADDRESS`).

    Returns:
        The result written to `suite.json`: settings, rows, breadths, runs, paths.

    Raises:
        TaskNotFound: For an unknown task id (before anything runs).
        ValueError: For a non-positive step or seed count, a `floor_from` of other settings,
            or `reuse` without `floor_from`, or naming BECCA or an unknown policy.
    """
    from world_procs.registry import canonical, interface, names

    if steps < 1 or seeds < 1:
        raise ValueError(f"bench_suite: steps and seeds must be >= 1, got {steps=} and {seeds=}")
    tasks = tuple(map(canonical, tasks)) or tuple(names())
    actions = {t: interface(t).n_actions for t in tasks}  # unknown ids fail here, with a hint
    reusable = {name for name in (*LEARNERS, "oracle") if name != "becca"}
    if reuse and (floor_from is None or not set(reuse) <= reusable):
        raise ValueError(
            f"bench_suite: reuse takes policies from floor_from, among {sorted(reusable)}; "
            f"got {list(reuse)} with floor_from={floor_from}"
        )
    reused: list[dict[str, Any]] = []
    if floor_from is not None:
        reused = [
            r
            for r in _reused_runs(floor_from, steps, seeds, block_steps, reuse)
            if r["job"]["task"] in actions
        ]
    have = {(r["job"]["task"], r["job"]["policy"], r["job"]["seed"]) for r in reused}
    policies = {t: [*LEARNERS, "random", "oracle", *trivial_policies(actions[t])] for t in tasks}
    jobs = [
        Job(t, p, s, steps, not in_process, block_steps)
        for t in tasks
        for p in policies[t]
        for s in range(seeds)
        if (t, p, s) not in have
    ]
    jobs.sort(key=lambda j: j.policy not in LEARNERS)  # the learners first: they are the longest
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = list(reused)
    from tqdm import tqdm

    bar = tqdm(
        total=len(jobs), unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    pool: Any
    if ray:
        from .suite_ray import RayPool

        pool = RayPool(ray_address)
    else:
        pool = LocalPool(workers or os.cpu_count() or 1, len(jobs))
    with pool:
        for r in pool.results(run_job, jobs):
            results.append(r)
            j, score = r["job"], r["score"]
            shown = "failed" if score is None else f"{score:+.3f}"
            bar.set_postfix_str(f"{j['task']}/{j['policy']} {shown}", refresh=False)
            bar.update(1)
    bar.close()
    workers = pool.workers
    rows = aggregate(tasks, results)
    result: dict[str, Any] = {
        "steps": steps,
        "seeds": seeds,
        "in_process": in_process,
        "block_steps": block_steps,
        "workers": workers,
        **({"ray": pool.info()} if ray else {}),
        "adequate_threshold": ADEQUATE,
        "floor_from": None if floor_from is None else str(floor_from),
        "rows": rows,
        "breadth": breadth(rows),
        "qlearn_breadth": breadth(rows, "qlearn_normalised"),
        "breadth_vs_random": breadth(rows, "vs_random"),
        "failures": sum(1 for r in results if r["error"] is not None),
        "wall_s": round(time.perf_counter() - t0, 1),
        "runs": sorted(
            results, key=lambda r: (r["job"]["task"], r["job"]["policy"], r["job"]["seed"])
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
            f"({result['wall_s']:.0f} s on {workers} workers; "
            f"wrote {', '.join(result['paths'].values())})"
        )
    return result

"""Whole runs of `becca run` and `becca launch` as subprocesses: the summary, and determinism by seed
against the in-process reference loop."""

from __future__ import annotations

import hashlib
import textwrap

import pytest
from becca_procs import ROLES, BeccaProcess, wait_gone

from agent_proc.random_agent import RandomAgent
from world_procs.inprocess import run_inprocess
from world_procs.registry import make

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

STEPS = 500


def reference(steps: int, seed: int) -> tuple[str, float]:
    """Digest and score of the same run in one process: the oracle for the distributed run."""
    agent = RandomAgent(9, 8, seed=seed)  # the agent process seeds its agent with the run's seed
    rewards = run_inprocess(make("grid1d"), agent, steps, seed=seed)
    return hashlib.sha256(rewards.astype("<f8").tobytes()).hexdigest(), float(
        rewards[-max(1, steps // 4) :].mean()
    )


def finished(args: list[str]) -> tuple[BeccaProcess, dict]:
    run = BeccaProcess(args)
    try:
        code = run.wait(90)
        assert code == 0, f"becca {' '.join(args)} exited {code}; stderr:\n{run.stderr}"
        left = wait_gone(run.child_modules(), 10)
        assert not left, f"children still running after the run: {left}"
        return run, run.summary()
    finally:
        run.cleanup()


@pytest.fixture(scope="module")
def seed0():
    """`becca run --agent random --steps 500 --json`, exactly as a user types it."""
    return finished(["run", "--agent", "random", "--steps", str(STEPS), "--json"])


def test_summary(seed0):
    run, s = seed0
    for key in (
        "run",
        "task",
        "agent",
        "steps",
        "seed",
        "score",
        "mean_reward",
        "rewards_received",
        "reward_digest",
        "steps_per_s",
        "first_step_s",
        "processes",
        "rejected",
        "supervisor",
    ):
        assert key in s, key
    assert (s["task"], s["agent"], s["steps"], s["seed"]) == ("grid1d", "random", STEPS, 0)
    assert s["rewards_received"] == STEPS
    assert isinstance(s["steps_per_s"], float) and s["steps_per_s"] > 0
    assert isinstance(s["score"], float) and -1.0 <= s["score"] <= 1.0
    assert s["run"].startswith("grid1d-")


def test_summary_processes(seed0):
    run, s = seed0
    procs = s["processes"]
    assert [p["name"] for p in procs] == list(ROLES)
    pids = [p["pid"] for p in procs]
    sup = s["supervisor"]["pid"]
    assert len(set(pids)) == len(pids) and sup not in pids
    assert sup == run.proc.pid  # the console script is the supervisor itself
    assert {p["name"]: p["pid"] for p in procs} == run.children  # as the children announced
    assert all(p["exit_code"] == 0 for p in procs)


def test_summary_no_rejections_on_a_clean_run(seed0):
    _, s = seed0
    assert s["rejected"] == {name: {} for name in sorted(ROLES)}
    assert s["supervisor"]["rejected"] == {}


def test_score_is_the_last_quarter_mean(seed0):
    _, s = seed0
    _, score = reference(STEPS, 0)
    assert s["score"] == pytest.approx(score, abs=1e-12)


def test_same_seed_same_run_and_equal_to_the_in_process_loop(seed0):
    _, first = seed0
    _, again = finished(
        ["run", "--agent", "random", "--steps", str(STEPS), "--json", "--no-progress", "--quiet"]
    )
    assert again["run"] != first["run"]
    assert again["reward_digest"] == first["reward_digest"]
    assert again["score"] == first["score"]
    digest, _ = reference(STEPS, 0)
    assert first["reward_digest"] == digest


def test_different_seed_different_run():
    _, s = finished(
        [
            "run",
            "--agent",
            "random",
            "--steps",
            str(STEPS),
            "--seed",
            "3",
            "--json",
            "--no-progress",
            "--quiet",
        ]
    )
    digest0, _ = reference(STEPS, 0)
    digest3, score3 = reference(STEPS, 3)
    assert s["seed"] == 3 and s["rewards_received"] == STEPS
    assert s["reward_digest"] != digest0
    assert s["reward_digest"] == digest3
    assert s["score"] == pytest.approx(score3, abs=1e-12)


def test_launch_file(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(
        textwrap.dedent("""
        # a small lockstep run
        [run]
        name = "launchtest"
        task = "grid1d"
        steps = 300
        seed = 4

        [process.world]      # steps the world
        step_timeout_s = 20.0
        [process.preprocess]
        [process.reward]
        [process.agent]
        agent = "random"
    """)
    )
    run, s = finished(["launch", str(path), "--json", "--no-progress"])
    assert (s["run"], s["task"], s["agent"], s["steps"], s["seed"]) == (
        "launchtest",
        "grid1d",
        "random",
        300,
        4,
    )
    assert s["rewards_received"] == 300
    assert s["reward_digest"] == reference(300, 4)[0]
    assert set(run.children) == set(ROLES)
    assert "ready on becca/launchtest/@alive/world" in run.stderr


def test_launch_file_overrides(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(
        "[run]\nsteps = 5000\nseed = 1\n"
        + "\n".join(f"[process.{r}]" for r in ROLES)
        + '\nagent = "random"\n'
    )
    _, s = finished(
        ["launch", str(path), "--steps", "200", "--seed", "6", "--json", "--no-progress", "--quiet"]
    )
    assert (s["steps"], s["seed"], s["rewards_received"]) == (200, 6, 200)
    assert s["reward_digest"] == reference(200, 6)[0]

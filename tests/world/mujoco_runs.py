"""What the MuJoCo world tests share: commands, seeded trajectories and `becca` runs.

Imported by test_mujoco_worlds.py and test_mujoco_robots.py (each skips without mujoco first).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
_SCRIPT = Path(sys.executable).with_name("becca")
BECCA = (
    [str(_SCRIPT)]
    if _SCRIPT.is_file()
    else [sys.executable, "-c", "from launch.cli import main; main()"]
)


def command(step, effort: float = 0.0) -> dict:
    return {"step": np.asarray(step, dtype=np.int64), "effort": np.array([effort])}


def seeded_run(world_cls, seed: int, keys: tuple[str, ...], steps: int) -> list[np.ndarray]:
    """The observed `keys` after each of `steps` random steps from `reset(seed)`."""
    world = world_cls()
    obs = world.reset(seed=seed)
    rng = np.random.default_rng(0)
    n = world_cls.command_spec["step"].shape[0]
    out = []
    for _ in range(steps):
        obs = world.step(command(rng.integers(-1, 2, n)))
        out += [obs[k] for k in keys]
    world.close()
    world.close()
    return out


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def assert_seeds_reproduce_and_differ(
    world_cls, keys: tuple[str, ...], steps: int = 8, others: tuple[int, ...] = (4, 5, 6)
) -> None:
    """Seed 3 gives the same observations twice, and another seed of `others` different ones."""
    run = seeded_run(world_cls, 3, keys, steps)
    assert _same(run, seeded_run(world_cls, 3, keys, steps))
    assert any(not _same(run, seeded_run(world_cls, s, keys, steps)) for s in others)


def becca(
    args: list[str], timeout_s: float = 90, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Runs `becca ARGS` (with `env` added to the environment) and fails unless it exits 0."""
    proc = subprocess.Popen(
        [*BECCA, *args],
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, f"becca {' '.join(args)} exited {proc.returncode}:\n{err}"
    return subprocess.CompletedProcess(args, proc.returncode, out, err)


def summary(proc: subprocess.CompletedProcess) -> dict:
    """The JSON summary `becca run --json` prints last."""
    return json.loads(proc.stdout.strip().splitlines()[-1])

"""`becca bench restart`: how long a world killed deep into a run takes to be back in step.

A real world process (`world_procs.nodes.world`, with a journal and snapshots in a temporary
folder) is driven in lockstep over Zenoh on loopback by this process, which plays supervisor
and preprocessing: it starts the run and answers every obs(k) with a command drawn from the
seed, up to obs(AT). Then the world is killed with SIGKILL and started again twice on the same
journal, as a restart policy would (the policy's backoff left out):

- with snapshots off (`--snapshot-every 0`): it replays every command since step 0;
- with snapshots (the default): it loads the last snapshot and replays the commands after it.

Each restart is timed from the spawn of the new process to its obs(AT) arriving here (the world
is then in step: its next command is answered as any other), so the time includes the process's
start (Python, the world's model, the Zenoh session). The second restart then goes on for
`--after` more steps, and the digest of the rewards of every step of the run (before and after
the kill) is compared with that of the same commands stepped in this process, uninterrupted.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["BenchRestart", "bench_restart"]

START_RESEND_S = 0.2
"""Re-send period of `start` until the world's obs(0) comes back (routes may still form)."""
WAIT_S = 600.0
"""Longest wait for any one thing the world should do (a full replay of a long run included)."""
CAME_BACK = re.compile(r"came back at step (\d+) \((replayed \d+ commands[^)]*), ([\d.]+) s\)")
"""The restarted world's log line: its step, what it replayed, and how long that took."""


@dataclass
class BenchRestart:
    """Restart-to-in-step time of a world killed at step AT: from its last snapshot, and by replay.

    See launch/bench/restart.py.
    """

    task: str = "grid1d"
    """Registered sim task whose world is killed."""
    at: int = 100_000
    """The step at which the world is killed (it has applied this many commands)."""
    after: int = 1_000
    """Steps run after the restart from the snapshot (their rewards are in the digest)."""
    snapshot_every: int | None = None
    """The world's `--snapshot-every` (default: the world's own default)."""
    seed: int = 0
    """Seed of the world and of the commands."""
    json: bool = False
    """Print the result as one JSON object."""

    def main(self) -> int:
        """Measures and prints; returns 1 if the digest changed, else 0."""
        result = bench_restart(self.task, self.at, self.after, self.snapshot_every, self.seed)
        if self.json:
            print(json.dumps(result))
        else:
            for name in ("snapshot", "full_replay"):
                r = result[name]
                print(
                    f"{name}: back in step {r['restart_to_in_step_s']:.2f} s after the spawn "
                    f"({r['replayed']}, in {r['come_back_s']:.2f} s)"
                )
            print(
                f"{result['task']}: killed at step {result['killed_at']}, snapshots every "
                f"{result['snapshot_every']} steps, driven at {result['drive_steps_per_s']} "
                f"steps/s; reward digest unchanged: {result['digest_unchanged']}"
            )
        return 0 if result["digest_unchanged"] else 1


def _actions(n_actions: int, seed: int) -> Iterator[np.ndarray]:
    """The run's actions, uniform random in [0, 1] from the seed: preprocessing makes the commands."""
    rng = np.random.default_rng(seed)
    while True:
        yield rng.random(n_actions)


def _digest(rewards: np.ndarray) -> str:
    """sha256 of the reward sequence, as the supervisor's summary computes it."""
    return hashlib.sha256(np.asarray(rewards, dtype="<f8").tobytes()).hexdigest()


def _reference(name: str, steps: int, seed: int) -> np.ndarray:
    """The rewards of the same commands stepped in this process, uninterrupted (`rollout`)."""
    from world_procs.inprocess import rollout
    from world_procs.registry import make

    with make(name) as task:
        actions = _actions(task.preprocess.n_actions, seed)
        return rollout(task, steps, seed, act=lambda obs, inputs, reward: next(actions))


class _Driver:
    """Plays supervisor and preprocessing for one world process: start, then command per obs."""

    def __init__(self, name: str, seed: int, total: int) -> None:
        from runtime.node import Node, NodeConfig
        from runtime.zenoh_config import ZenohSettings, free_port
        from schemas.messages import Command, Control, Observation
        from world_procs.registry import make

        self.task = make(name)
        self.seed = seed
        self.port = free_port()
        cfg = NodeConfig(
            run=f"bench-restart-{os.getpid()}",
            zenoh=ZenohSettings(listen=(f"tcp/127.0.0.1:{self.port}",), multicast=False),
        )
        self.node = Node("bench", cfg, self.task.interface()).__enter__()
        self._command_out = self.node.publisher(self.node.keys.command)
        self._control_out = self.node.publisher(self.node.keys.control)
        self._classes = (Command, Control)
        self._actions = _actions(self.task.preprocess.n_actions, seed)
        self.rewards = np.full(total, np.nan)
        self.last_obs: dict[str, np.ndarray] | None = None
        self._lock = threading.Lock()
        self._expect = 0
        """The step of the observation awaited (or held, once booked, until `_until` grows)."""
        self._held = False
        """obs(_expect) is booked and not yet answered: the target was reached."""
        self._until = 0
        self._since_ns = 0
        """Observations stamped before this are a killed world's re-sends, never the new one's."""
        self._reached = threading.Event()
        self.node.subscribe(self.node.keys.obs, Observation, self._on_obs)

    def world(self, journal: Path, log: Path, snapshot_every: int | None) -> subprocess.Popen:
        """Starts a world process on `journal`, its log going to `log`."""
        cmd = [sys.executable, "-m", "world_procs.nodes.world", "--run", self.node.keys.run]
        cmd += ["--task", self.task.name, "--seed", str(self.seed), "--journal", str(journal)]
        if snapshot_every is not None:
            cmd += ["--snapshot-every", str(snapshot_every)]
        cmd += ["--zenoh.connect", f"tcp/127.0.0.1:{self.port}", "--zenoh.listen"]
        cmd += ["tcp/127.0.0.1:0", "--zenoh.multicast", "False"]
        with log.open("ab") as out:
            return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=out)

    def _on_obs(self, msg: Any) -> None:
        """Books obs(k)'s reward and, short of the target, answers it with command(k)."""
        with self._lock:
            if msg.step != self._expect or msg.stamp_ns < self._since_ns:
                return  # a re-send, or a killed world's last words
            self.last_obs = msg.arrays
            if msg.step < len(self.rewards):
                self.rewards[msg.step] = self.task.reward.reward(msg.arrays)
            self._answer()

    def _answer(self) -> None:
        """Answers the booked obs(_expect) with its command, or holds it at the target."""
        k = self._expect
        if k >= self._until:
            self._held = True
            self._reached.set()
            return
        self._expect, self._held = k + 1, False
        command = self.task.preprocess.command(next(self._actions))
        self._command_out.send(self._classes[0], k, arrays=command)

    def run_to(self, step: int, start: bool = False) -> None:
        """Waits for obs(`step`), answering each observation before it; `start` starts the run."""
        with self._lock:
            self._until = step
            self._reached.clear()
            if self._held:
                self._answer()
        deadline = time.monotonic() + WAIT_S
        while not self._reached.wait(START_RESEND_S if start else 1.0):
            if start:
                self._control_out.send(self._classes[1], 0, kind="start", seed=self.seed, steps=0)
            if self.node.stopping.is_set():
                raise RuntimeError("bench restart: interrupted")
            if time.monotonic() > deadline:
                raise RuntimeError(f"bench restart: no obs({self._expect}) in {WAIT_S:g} s")

    def expect_again(self, step: int) -> None:
        """The next observation to wait for is obs(`step`) once more, from a world started now."""
        with self._lock:
            self._expect, self._held, self._since_ns = step, False, time.time_ns()

    def close(self) -> None:
        """Leaves the bus and closes the task."""
        self.node.close()
        self.task.close()


def _kill(proc: subprocess.Popen) -> None:
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()


def _restart(driver: _Driver, at: int, journal: Path, log: Path, every: int | None) -> dict:
    """Starts the world again on the journal; times the spawn to its obs(at) arriving here."""
    driver.expect_again(at)
    before = driver.last_obs
    t0 = time.perf_counter()
    proc = driver.world(journal, log, every)
    driver.run_to(at)
    took = time.perf_counter() - t0
    assert before is not None and driver.last_obs is not None
    same = all(np.array_equal(before[n], driver.last_obs[n]) for n in before)
    text = log.read_text()
    lines = CAME_BACK.findall(text)
    if not lines:
        raise RuntimeError(f"bench restart: the world never said it came back:\n{text[-2000:]}")
    step, replayed, come_back_s = lines[-1]
    if int(step) != at:
        raise RuntimeError(f"bench restart: the world came back at step {step}, not at {at}")
    if not same:
        raise RuntimeError(
            f"bench restart: the restarted world's obs({at}) is not its first self's"
        )
    return {
        "proc": proc,
        "restart_to_in_step_s": round(took, 3),
        "come_back_s": float(come_back_s),
        "replayed": replayed,
    }


def bench_restart(
    name: str = "grid1d",
    at: int = 100_000,
    after: int = 1_000,
    snapshot_every: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Kills a world at step `at` and times its restart from a snapshot and by full replay.

    Args:
        name: Registered sim task.
        at: Step at which the world is killed.
        after: Steps run after the restart from the snapshot.
        snapshot_every: The world's `--snapshot-every` (None: its default).
        seed: Seed of the world and of the commands.

    Returns:
        {"task", "killed_at", "snapshot_every", "drive_steps_per_s", "snapshot": {...},
        "full_replay": {...}, "digest_unchanged", "reward_digest"}; each restart has
        `restart_to_in_step_s` (spawn to obs(at) here), `come_back_s` (the world's own
        rebuild) and `replayed` (its words).
    """
    from runtime.snapshot import SNAPSHOT_EVERY

    if at < 1 or after < 1:
        raise ValueError(f"bench restart: --at and --after must be >= 1, got {at} and {after}")
    total = at + after
    driver = _Driver(name, seed, total)
    procs: list[subprocess.Popen] = []
    with tempfile.TemporaryDirectory(prefix="becca-bench-restart-") as tmp:
        journal, log = Path(tmp) / "journal", Path(tmp) / "world.log"
        try:
            procs.append(driver.world(journal, log, snapshot_every))
            t0 = time.perf_counter()
            driver.run_to(at, start=True)
            drive = at / (time.perf_counter() - t0)
            _kill(procs[-1])
            full = _restart(driver, at, journal, log, 0)
            procs.append(full.pop("proc"))
            _kill(procs[-1])
            snap = _restart(driver, at, journal, log, snapshot_every)
            procs.append(snap.pop("proc"))
            driver.run_to(total)
        finally:
            for p in procs:
                if p.poll() is None:
                    p.terminate()
                    p.wait()
            driver.close()
    reference = _reference(name, total, seed)
    return {
        "task": name,
        "killed_at": at,
        "snapshot_every": SNAPSHOT_EVERY if snapshot_every is None else snapshot_every,
        "drive_steps_per_s": round(drive, 1),
        "snapshot": snap,
        "full_replay": full,
        "digest_unchanged": _digest(driver.rewards) == _digest(reference),
        "reward_digest": _digest(driver.rewards),
    }

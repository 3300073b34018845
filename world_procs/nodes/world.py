"""World process: steps a world in lockstep with the run.

On `start` it resets the world from the seed, publishes the world's scene if it has one (its
bodies and cameras, for recorders and viewers; `runtime.latched` answers those that join later)
and obs(0); each command(k) steps it and publishes obs(k+1), until the run's step count is
reached, when it announces `done`.
Until the first command arrives it re-sends obs(0) (every stage answers a repeated step with
the same output), so a peer whose routes are still forming cannot lose the first step. After
that a missing command is a timeout error naming the step, never a hang.

With a journal (`--journal FILE`, or one in the state folder its launcher gives a world with a
restart policy) the world writes its seed and each command to the file before applying it, and
every `--snapshot-every` steps a snapshot of its state beside it. Restarted by its launcher, it
reads them back and goes on at the run's current step without a new `start`: a world that
declares `on_restart = "resume"` loads its last snapshot and replays the commands after it, or
replays them all from the seed (its state is then exactly its previous self's), one that
declares "reset" starts afresh from the seed (`comeback.py`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tyro

from runtime.journal import Journal
from runtime.latched import LatchedPublisher
from runtime.node import Node, NodeConfig, Publisher, configure_logging
from runtime.renamed_flags import refuse_renamed_flags
from runtime.snapshot import SNAPSHOT_EVERY, Snapshots
from schemas.messages import Command, Control, Observation, WorldScene

from ..base import Arrays, World
from ..registry import make
from .comeback import come_back, snapshot_record
from .pacer import Pacer, control_period

RENAMED_FLAGS = {"--realtime": "--wall-clock"}
"""Flags of this process that were renamed (issue 26: "realtime" named four things)."""
FIRST_STEP_RESEND_S = 0.2
"""Re-send period of obs(0) while no command(0) has come back."""
STALL_RESEND_S = 1.0
"""Re-send period of obs(k) when command(k) is late: a stage restarted by its policy joins the
run by answering it (every stage answers a repeated step with the same output)."""


@dataclass
class WorldConfig(NodeConfig):
    """World process of a lockstep run."""

    task: str = "grid1d"
    """Registered task whose world this process steps."""
    step_timeout_s: float = 10.0
    """Longest wait for a command, once the observation is out and while every process of the
    run is on the bus, before the run is declared stalled (a process that is off the bus is
    its launcher's to bring back)."""
    wall_clock: bool = False
    """Step at wall-clock rate: each observation goes out one control_timestep (simulated
    seconds per agent step) after the previous one (MuJoCo worlds); default: as fast as the
    run allows."""
    journal: Path | None = None
    """Journal the seed and every command here; if the file has records, come back from them
    (default: `journal` in the state folder its launcher gives a world with a restart policy)."""
    snapshot_every: int = SNAPSHOT_EVERY
    """With a journal, snapshot the world's state every this many steps (in a folder beside
    the journal), so that a restart replays only the commands after the last snapshot; 0: no
    snapshots, a restart replays every command from the seed."""

    def __post_init__(self) -> None:
        if self.snapshot_every < 0:
            raise ValueError(f"--snapshot-every must be >= 0 (0: off), got {self.snapshot_every}")

    def journal_path(self) -> Path | None:
        """The journal this world keeps: `--journal`, else one in its state folder, else none."""
        if self.journal is not None:
            return self.journal
        return None if self.state_dir is None else self.state_dir / "journal"


class WorldProcess:
    """The world's side of the lockstep protocol."""

    def __init__(self, node: Node, cfg: WorldConfig, world: World) -> None:
        self.node = node
        self.cfg = cfg
        self.world = world
        self.pacer = (
            Pacer(control_period(self.world, cfg.task), node.lock) if cfg.wall_clock else None
        )
        self.obs_out: Publisher = node.publisher(node.keys.obs)
        self.control_out: Publisher = node.publisher(node.keys.control)
        self.scene = world.scene()
        self.scene_out = None if self.scene is None else LatchedPublisher(node, node.keys.scene)
        self.step: int | None = None
        self.steps = 0
        self.last_obs = b""
        self.last_sent = 0.0
        self.last_progress = 0.0
        """When the current step's observation went out, or the wait for it last paused."""
        self.published = 0.0
        """When the current step's observation first went out."""
        self.done = False
        self.applied = 0
        """Commands this process applied (a restarted one re-sends faster until its first)."""
        self.rejoin_obs: Arrays | None = None
        """A restarted world's first observation, published once the node is announced."""
        self.journal: Journal | None = None
        self.snapshots: Snapshots | None = None
        self.head: dict[str, Any] = {}
        """The run's start as journalled: what a snapshot's state starts from."""
        path = cfg.journal_path()
        if path is not None:
            if cfg.snapshot_every and world.on_restart == "resume":
                self.snapshots = Snapshots.beside(path, node.log)
                node.log.info(
                    "snapshots every %d steps in %s", cfg.snapshot_every, self.snapshots.folder
                )
            self.journal = Journal(path)
            self._come_back(path)
        node.follow_control(self.on_control)
        node.subscribe(node.keys.command, Command, self.on_command, with_bytes=True)

    def _come_back(self, journal: Path) -> None:
        """Rebuilds (or resets) the world from its previous self's journal, at the run's step."""
        back = come_back(self.world, journal, self.snapshots, self.node.iface)
        if back is None:
            return  # it died before the run started: wait for `start` like a fresh one
        self.head, self.step, self.steps = back.head, back.step, back.head["steps"]
        self.node.last_step = self.step - 1
        if self.world.on_restart == "reset":  # a later restart replays from this point
            self.journal_start(self.head["start"])
        if self.steps and self.step >= self.steps:
            self.done = True
        else:
            self.rejoin_obs = back.obs
        self.node.log.info("came back at step %d (%s)", self.step, back.how)

    def journal_start(self, seed: int | None) -> None:
        """Journals where the world's state starts from: a seed at the current step."""
        self.head = {"start": seed, "steps": self.steps, "step": self.step}
        if self.journal is not None:
            self.journal.append(self.head)

    def _snapshot(self, obs: Arrays) -> None:
        """Snapshots the world's state at the current step, just after its command's record."""
        assert self.snapshots is not None and self.journal is not None and self.step is not None
        record = snapshot_record(self.head, self.world, obs)
        if record is None:  # the world gives no state: restarts replay from the seed
            self.node.log.info("%s gives no state: no snapshots", type(self.world).__name__)
            self.snapshots = None
            return
        try:
            self.snapshots.save(self.step, self.journal, record)
        except OSError as exc:  # a full disk costs the fast restart, never the run
            self.node.log.warning("snapshot at step %d not written: %s", self.step, exc)

    def _publish_scene(self) -> None:
        """Publishes the world's scene, once, before its first observation (or its comeback's)."""
        if self.scene_out is not None and not self.scene_out.sent:
            assert self.step is not None
            self.scene_out.send(WorldScene, self.step, scene=self.scene)

    def _publish(self, obs: dict) -> None:
        assert self.step is not None
        self.last_obs = self.obs_out.send(Observation, self.step, arrays=obs)
        self.last_sent = self.last_progress = self.published = time.monotonic()

    def on_control(self, msg: Control) -> None:
        """Starts once: later starts are re-sends."""
        if msg.kind == "start" and self.step is None:
            self.steps = msg.steps or 0
            self.step = msg.step
            self.node.log.info("start: seed %s, %d steps", msg.seed, self.steps)
            self.journal_start(msg.seed)
            obs = self.world.reset(seed=msg.seed)
            self._publish_scene()
            self._publish(obs)
            if self.pacer is not None:
                self.pacer.mark()

    def on_command(self, msg: Command, data: bytes) -> None:
        """Applies command(k) (`data`: its bytes) for the current step; older ones are re-sends."""
        if self.step is None or self.done or msg.step != self.step:
            return
        if self.journal is not None:  # before applying: a restart replays every applied command
            self.journal.append({"command": data})
        obs = self.world.step(msg.arrays)
        self.applied += 1
        self.rejoin_obs = None  # the step it was for is answered (its predecessor's copy went out)
        self.node.last_step = self.step
        self.step += 1
        if self.snapshots is not None and self.step % self.cfg.snapshot_every == 0:
            self._snapshot(obs)
        if self.steps and self.step >= self.steps:
            self.done = True
            self.control_out.send(Control, self.step, kind="done")
            self.node.log.info("done after %d steps", self.step)
        elif self.pacer is not None:
            self.pacer.publish(lambda: self._publish_unless_stopped(obs))
        else:
            self._publish(obs)

    def close(self) -> None:
        """Drops a paced observation still waiting and closes the journal (idempotent)."""
        if self.pacer is not None:
            self.pacer.cancel()
        if self.journal is not None:
            self.journal.close()

    def _publish_unless_stopped(self, obs: dict) -> None:
        if not self.node.stopping.is_set():
            self._publish(obs)

    def tick(self) -> None:
        """Re-sends an unanswered observation; fails the run on a stalled step."""
        if self.step is None or self.done:
            return
        if self.rejoin_obs is not None:
            obs, self.rejoin_obs = self.rejoin_obs, None
            self._publish_scene()
            self._publish(obs)
            return
        now = time.monotonic()
        if not self.node.gate.open or self.node.gate.held:
            # a process is off the bus (its launcher brings it back), or the observation waits
            # for the readers' window: nothing is late, and nothing to send again yet
            self.last_progress = self.last_sent = now
            return
        period = FIRST_STEP_RESEND_S if not self.applied else STALL_RESEND_S
        if now - self.last_progress > self.cfg.step_timeout_s:
            self.node.fail(
                f"timed out after {self.cfg.step_timeout_s:g} s waiting for command({self.step}) "
                f"on {self.node.keys.command}"
            )
        elif now - self.last_sent > period:
            if self.node.last_step >= 0:
                self.node.log.warning(
                    "no command(%d) for %.0f s: re-sending obs(%d)",
                    self.step,
                    now - self.published,
                    self.step,
                )
            self.obs_out.put_raw(self.last_obs)
            self.last_sent = now


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.nodes.world`."""
    refuse_renamed_flags("world_procs.nodes.world", RENAMED_FLAGS, argv)
    cfg = tyro.cli(WorldConfig, args=argv)
    configure_logging("world", cfg.log_level)
    with make(cfg.task) as task:
        world = task.world  # the process's one world; the interface is read from it
        with Node("world", cfg, task.interface()) as node:
            proc = WorldProcess(node, cfg, world)
            try:
                node.announce()
                return node.run_forever(proc.tick)
            finally:
                proc.close()


if __name__ == "__main__":
    sys.exit(main())

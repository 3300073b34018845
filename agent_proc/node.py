"""Agent process: pairs sensors(k) with reward(k), steps the agent once, publishes action(k).

The step goes in three parts (`agents.Stepwise`): the agent perceives sensors(k) as soon as they
come, decides once reward(k) is there too, and reflects once action(k) is on its way (on the
main thread, `Node.after`), so the loop waits only for the part that needs the reward. A
checkpoint is taken between two steps: a query that comes in the middle of one is answered
when it ends.

The agent knows no world: it asks the run's preprocessing for the run's interface
(`becca/<run>/preprocess/interface`) and builds the agent for it, or checks that the checkpoint
it starts from was trained on it. A workstation that runs only the agent needs neither MuJoCo
nor Gymnasium, and a new world needs no change here.

A repeated input for the step just acted on is answered with the same action (the lockstep
protocol's re-send rule), so the agent never steps twice for one step. A learning agent also
answers queries for its checkpoint (from the moment it has one, so an agent started from a file
serves it even with no run to join), can start from a checkpoint file, saves one every N steps
and at exit, and publishes its internals (groups, features, model size) for plots whenever
a subscriber (the recorder, a viewer) listens.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tyro
import zenoh

from runtime.node import Node, NodeConfig, configure_logging
from runtime.renamed_flags import refuse_renamed_flags
from schemas.interface import agent_inputs
from schemas.messages import Action, Reward, Sensors, Stats

from .agents import Stepwise, agent_class, inputs_of, make_agent
from .checkpoint import CheckpointError

RENAMED_FLAGS = {"--realtime": "--skip-missed-steps"}
"""Flags of this process that were renamed (issue 26: "realtime" named four things)."""


@dataclass
class AgentConfig(NodeConfig):
    """Agent process of a run (its seed is the run's `--seed`)."""

    agent: str = "becca"
    """Agent to run: becca (the paper's agent), qlearn (tabular Q-learning) or random (chance)."""
    checkpoint: Path | None = None
    """Start from this checkpoint file instead of a fresh agent."""
    save_to: Path | None = None
    """Write the agent's checkpoint here every `save_every` steps and at exit."""
    save_every: int = 0
    """Steps between checkpoint saves (0: only at exit). Restarted (`--restarted`), the agent
    starts from `save_to` if it exists and joins the run at whatever step it is at."""
    internals_every: int = 1
    """Publish the agent's internals every this many steps (0: never), while anyone (a recorder,
    a viewer) subscribes to them."""
    checkpoint_from: str | None = None
    """Start from the checkpoint a running agent serves on this key, e.g.
    becca/<sim-run>/agent/checkpoint (the bytes are verified like a file's, never unpickled)."""
    checkpoint_timeout_s: float = 10.0
    """Longest wait for the --checkpoint-from reply."""
    skip_missed_steps: bool = False
    """The world runs by the clock (a hardware task's): when a newer step arrives before this one
    is complete, skip to it (a lockstep world never sends one)."""


class AgentProcess:
    """The agent's side of the lockstep protocol; `start()` once the run's interface is known."""

    def __init__(self, node: Node, cfg: AgentConfig) -> None:
        self.node = node
        self.cfg = cfg
        self.cls = agent_class(cfg.agent)
        self.joining = cfg.restarted and cfg.save_to is not None
        """True until the first step: a restarted agent takes the run's current step as its own."""
        if self.joining and cfg.save_to is not None and cfg.save_to.is_file():
            cfg.checkpoint = cfg.save_to
        self.agent: Any = None
        self.learns = False
        self.next_step = 0
        self.skipped = 0
        """Steps a clocked world moved past before this agent had both inputs."""
        self.perceived = -1
        """The step whose sensors the agent has perceived, until it has acted on it (else -1)."""
        self.waiting: list[zenoh.Query] = []
        """Checkpoint queries that came in the middle of a step, answered at its end."""
        if cfg.checkpoint is not None or cfg.checkpoint_from is not None:
            if not hasattr(self.cls, "load"):
                raise SystemExit(f"agent {cfg.agent!r} has no checkpoints; drop --checkpoint")
            if cfg.checkpoint is not None:
                self.agent = self.cls.load(cfg.checkpoint)
            else:
                self.agent = self.cls.from_bytes(self._pull(), source=cfg.checkpoint_from)
            self._serve_checkpoint()  # at once: even with no run to join
        node.follow_control()  # a `stop` ends the wait for the interface, too

    def start(self) -> None:
        """Builds (or checks) the agent for the node's interface and joins the step loop.

        Raises:
            CheckpointError: The checkpoint was trained on another interface.
        """
        node, cfg = self.node, self.cfg
        iface = node.iface
        assert iface is not None
        if self.agent is not None:
            n_inputs, input_names = inputs_of(iface)
            self.agent.check_interface(
                n_inputs, iface.n_actions, input_names, iface.action_names, iface.family
            )
            node.log.info(
                "resumed from %s at agent step %d",
                cfg.checkpoint or cfg.checkpoint_from,
                self.agent.step_count,
            )
        else:
            self.agent = make_agent(cfg.agent, iface, seed=cfg.seed)
            self._serve_checkpoint()
        self.action_out = node.publisher(node.keys.action)
        self.internals_out = (
            node.publisher(node.keys.stream(node.name, "internals"), readers_only=True)
            if self.learns
            else None
        )
        self.sensors: Sensors | None = None
        self.reward: Reward | None = None
        self.acted: tuple[int, bytes] | None = None
        self.stepwise = Stepwise(self.agent)
        node.subscribe(node.keys.sensors, Sensors, self.on_sensors)
        node.subscribe(node.keys.reward, Reward, self.on_reward)

    def _serve_checkpoint(self) -> None:
        """Answers checkpoint queries, if this agent learns (has a checkpoint to give)."""
        self.learns = hasattr(self.agent, "to_bytes")
        if self.learns:
            self.queryable = self.node.session.declare_queryable(
                self.node.keys.checkpoint, self.on_checkpoint_query
            )
            self.node.log.info("serving the checkpoint on %s", self.node.keys.checkpoint)

    def _pull(self) -> bytes:
        """The checkpoint bytes served on `checkpoint_from`; raises SystemExit when none come."""
        key = self.cfg.checkpoint_from
        assert key is not None
        t0 = time.monotonic()
        for reply in self.node.session.get(key, timeout=self.cfg.checkpoint_timeout_s):
            if reply.ok is not None:
                data = reply.ok.payload.to_bytes()
                self.node.log.info(
                    "pulled checkpoint from %s (%d bytes) in %.2f s",
                    key,
                    len(data),
                    time.monotonic() - t0,
                )
                return data
            self.node.log.warning("checkpoint query %s answered with an error", key)
        raise SystemExit(
            f"no agent served a checkpoint on {key} within {self.cfg.checkpoint_timeout_s:g} s"
            " (is the sim run's agent still up, and is this machine on its bus?)"
        )

    def on_sensors(self, msg: Sensors) -> None:
        """Perceives sensors(k) at once; acts once reward(k) is here too."""
        if self._fresh(msg.step):
            self.sensors = msg
            self._perceive(msg)
            self._maybe_act()

    def on_reward(self, msg: Reward) -> None:
        """Holds reward(k) until sensors(k) is here too."""
        if self._fresh(msg.step):
            self.reward = msg
            self._maybe_act()

    def _fresh(self, step: int) -> bool:
        if (self.joining or self.cfg.skip_missed_steps) and step > self.next_step:
            if self.joining:
                self.node.log.info("joining the run at step %d", step)
            else:
                self.skipped += step - self.next_step
                self.node.log.warning("skipped to step %d (%d skipped)", step, self.skipped)
            self.next_step = step
        self.joining = False
        if self.acted is not None and step == self.acted[0]:
            self.action_out.put_raw(self.acted[1])  # the sender re-sent: answer again
        return step == self.next_step

    def _perceive(self, msg: Sensors) -> None:
        """Starts step k on its sensors, once (a re-sent copy of them changes nothing)."""
        if self.perceived != msg.step:
            self.stepwise.perceive(agent_inputs(msg.values, msg.basic))
            self.perceived = msg.step

    def _maybe_act(self) -> None:
        s, r = self.sensors, self.reward
        if s is None or r is None or s.step != self.next_step or r.step != self.next_step:
            return
        k = self.next_step
        self._perceive(s)
        action = self.stepwise.decide(r.value)
        self.acted = (k, self.action_out.send(Action, k, values=action))
        self.node.last_step = k
        self.next_step = k + 1
        if self.stepwise.reflects:
            self.node.after(self._end_step)  # once the action is on its way
        else:
            self._end_step()

    def _end_step(self) -> None:
        """What the step learns after its action, then what waited for the step to end."""
        self.stepwise.reflect()
        k, self.perceived = self.perceived, -1
        for query in self.waiting:  # asked for in the middle of this step
            self._reply_checkpoint(query)
        self.waiting.clear()
        if (
            self.internals_out is not None
            and self.cfg.internals_every
            and k % self.cfg.internals_every == 0
            and self.internals_out.matched()  # nobody listening: keep it off the step's path
        ):
            self.internals_out.send(Stats, k, values=self.agent.stats())
        if self.cfg.save_every and self.cfg.save_to and (k + 1) % self.cfg.save_every == 0:
            self.save()

    def on_checkpoint_query(self, query: zenoh.Query) -> None:
        """Replies with the current checkpoint bytes, taken between two steps.

        The reply (megabytes) goes out from a thread of its own: on a process whose Zenoh runs on
        one thread (the loop's, `launch.placement`) a put that large from this handler would wait
        for the very thread it holds.
        """
        with self.node.lock:
            self.node.settle()
            if self.perceived >= 0:
                self.waiting.append(query)
            else:
                self._reply_checkpoint(query)

    def _reply_checkpoint(self, query: zenoh.Query) -> None:
        """Takes the checkpoint now (under the node's lock) and replies from a thread of its own."""
        data, step = self.agent.to_bytes(), self.next_step

        def reply() -> None:
            try:
                query.reply(self.node.keys.checkpoint, data)
            finally:
                query.drop()  # the query ends when its last reply is out
            self.node.log.info("served checkpoint (%d bytes) at step %d", len(data), step)

        threading.Thread(target=reply, name="checkpoint-reply", daemon=True).start()

    def save(self) -> None:
        """Writes the checkpoint atomically to `save_to`.

        Stopped in the middle of a step (its sensors came, its reward never did), the agent keeps
        what it learned from those sensors: the step is lost as a clocked world's missed step is.
        """
        assert self.cfg.save_to is not None
        if self.perceived >= 0:
            self.node.log.info("stopping in step %d: its reward never came", self.perceived)
        t0 = time.perf_counter()
        self.agent.save(self.cfg.save_to)
        self.node.log.info(
            "saved checkpoint %s at step %d in %.0f ms",
            self.cfg.save_to,
            self.next_step,
            1e3 * (time.perf_counter() - t0),
        )

    def extra_stats(self) -> dict[str, Any]:
        """The agent's numbers in its stats (skipped steps, checkpoint, model size)."""
        checkpoint = self.cfg.save_to if self.learns else None
        return {
            "agent": self.cfg.agent,
            "skipped_steps": self.skipped,
            "checkpoint": None if checkpoint is None else str(checkpoint),
        } | ({"model_entries": self.agent.stats()["model_entries"]} if self.learns else {})


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m agent_proc.node`."""
    refuse_renamed_flags("agent_proc.node", RENAMED_FLAGS, argv)
    cfg = tyro.cli(AgentConfig, args=argv)
    configure_logging("agent", cfg.log_level)
    with Node("agent", cfg) as node:
        try:
            proc = AgentProcess(node, cfg)
            if node.await_interface() is None:  # stopped before the run's preprocessing answered
                return 0
            proc.start()
        except CheckpointError as e:  # unreadable, or trained on another interface
            node.log.error("cannot start from the checkpoint: %s", e)
            return 2
        node.extra_stats = proc.extra_stats
        node.announce()
        code = node.run_forever()
        if proc.learns and cfg.save_to is not None:
            proc.save()
    return code


if __name__ == "__main__":
    sys.exit(main())

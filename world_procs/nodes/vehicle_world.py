"""Vehicle world process: steps a vehicle world by the clock, for hardware tasks (`mavlink3d`).

Before it announces itself it starts the vehicle (take-off, first cell), so the run begins
with the vehicle in the air. On `start` it publishes obs(0), then obs(k+1) every `--period`
whatever happens: command(k) is applied the moment it arrives; a step with no command holds
the target and is counted (`missed_commands`), as is a command that comes after its step
(`late_commands`). When the agent's liveliness token goes, or (once the run has started) no
command comes for `--agent-timeout-s`, the link's failsafe holds the vehicle, then lands it
after `--land-after-s`; until `start` the vehicle hovers over its first cell. On `stop`,
SIGINT or SIGTERM it lands and disarms before exiting.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Annotated, Any

import tyro
import zenoh

from mavlink.vehicle import VehicleConfig
from runtime.node import Node, NodeConfig, Publisher, configure_logging
from schemas.messages import Command, Control, Observation

from ..registry import interface, make
from ..vehicle.clocked import ClockedWorld

TICK_S = 0.005
"""Scheduler resolution: how late past its period an observation may go out."""


@dataclass
class VehicleWorldConfig(NodeConfig):
    """World process of a hardware run: a vehicle, stepped by the clock."""

    task: str = "mavlink3d"
    """Registered hardware task whose world this process steps."""
    period: float = 1.0
    """Seconds per agent step."""
    vehicle: Annotated[VehicleConfig, tyro.conf.arg(name="")] = field(default_factory=VehicleConfig)
    """How the link reaches and protects the vehicle: its flags (`--vehicle ADDRESS`, `--baud`,
    `--max-speed`, the timeouts) are `mavlink.vehicle.VehicleConfig`'s, declared there once."""


class VehicleWorldProcess:
    """The clock-driven side of a run: observe every period, apply commands as they come."""

    def __init__(self, node: Node, cfg: VehicleWorldConfig, world: ClockedWorld) -> None:
        self.node = node
        self.cfg = cfg
        self.world = world
        self.obs_out: Publisher = node.publisher(node.keys.obs)
        self.control_out: Publisher = node.publisher(node.keys.control)
        self.step: int | None = None
        self.steps = 0
        self.next_at = 0.0
        self.applied = False
        self.done = False
        self.missed = 0
        self.late = 0
        self.overruns = 0
        node.follow_control(self.on_control)
        node.subscribe(node.keys.command, Command, self.on_command)
        self._agent_watch = node.session.liveliness().declare_subscriber(
            node.keys.alive("agent"), self.on_agent_token, history=True
        )

    def on_agent_token(self, sample: zenoh.Sample) -> None:
        """The agent's token came or went: the world leaves or enters its safe state."""
        gone = sample.kind == zenoh.SampleKind.DELETE
        with self.node.lock:
            self.world.agent_lost(gone)
        if gone:
            self.node.log.warning("agent's liveliness token gone: vehicle failsafe")
        else:
            self.node.log.info("agent present")

    def on_control(self, msg: Control) -> None:
        """Starts once: obs(0) now, the next observation one period later."""
        if msg.kind == "start" and self.step is None:
            self.steps = msg.steps or 0
            self.step = 0
            self.node.log.info("start: %d steps of %g s", self.steps, self.cfg.period)
            self.world.begin()
            self._publish()

    def _publish(self) -> None:
        assert self.step is not None
        self.obs_out.send(Observation, self.step, arrays=self.world.observe())
        self.applied = False
        now = time.monotonic()
        if self.next_at and now - self.next_at > self.cfg.period:
            self.overruns += 1
        self.next_at = (
            max(self.next_at + self.cfg.period, now) if self.next_at else now + self.cfg.period
        )

    def on_command(self, msg: Command) -> None:
        """Applies command(k) for the step just observed; a command for an older step is late."""
        if self.step is None or self.done:
            return
        if msg.step != self.step or self.applied:
            if msg.step < self.step:
                self.late += 1
            return
        self.world.apply(msg.arrays)
        self.applied = True

    def tick(self) -> None:
        """Observes and publishes when the period is up, command or not."""
        if self.step is None or self.done or time.monotonic() < self.next_at:
            return
        if not self.applied:
            self.missed += 1
            if self.missed <= 5 or self.missed % 100 == 0:
                self.node.log.warning(
                    "no command(%d) in its period: holding (%d missed)", self.step, self.missed
                )
        self.node.last_step = self.step
        self.step += 1
        if self.steps and self.step >= self.steps:
            self.done = True
            self.control_out.send(Control, self.step, kind="done")
            self.node.log.info("done after %d steps (%s)", self.step, self.extra_stats())
        else:
            self._publish()

    def extra_stats(self) -> dict[str, Any]:
        """Missed, late and overrun steps, and the world's own (vehicle) numbers."""
        return {
            "missed_commands": self.missed,
            "late_commands": self.late,
            "overruns": self.overruns,
        } | self.world.stats()


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.nodes.vehicle_world`."""
    cfg = tyro.cli(VehicleWorldConfig, args=argv)
    log = configure_logging("world", cfg.log_level)
    with Node("world", cfg, interface(cfg.task)) as node:
        world = make(cfg.task, vehicle=cfg.vehicle, period_s=cfg.period, abort=node.stopping).world
        if not isinstance(world, ClockedWorld):
            log.error(
                "task %r is not a clocked world; run it with world_procs.nodes.world", cfg.task
            )
            world.close()
            return 2
        try:
            try:
                world.reset()
            except Exception as e:  # start-up failed: say why, land if in the air
                if node.stopping.is_set():  # SIGINT/SIGTERM during start-up: not a failure
                    log.info("stopped during start-up: %s", e)
                    return 0
                node.fail(f"vehicle start-up failed: {e}")
                return 1
            proc = VehicleWorldProcess(node, cfg, world)
            node.extra_stats = proc.extra_stats
            node.announce()
            code = node.run_forever(proc.tick, period_s=TICK_S)
        finally:
            world.close()
    return code


if __name__ == "__main__":
    sys.exit(main())

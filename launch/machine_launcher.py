"""The launcher of a machine that does not hold the supervisor role in a multi-machine run.

`becca launch FILE --machine NAME` on such a machine starts a `MachineLauncher`: it opens a
session on the machine's endpoints, announces itself (`becca/<run>/@machine/<name>`), spawns the
machine's processes and watches them (a `Children`, as the supervisor's), restarting what their
policy restarts. The supervisor on its own machine gates the start on every process's liveliness
token and follows the run; when its `stop` arrives the launcher lets its processes stop, and
exits 0 if the run ended normally. If the supervisor's machine leaves the bus mid-run without a
`stop`, the launcher stops its processes and exits 1.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import zenoh

from runtime.zenoh_config import build_config
from schemas.keys import RunKeys
from schemas.messages import Control

from .children import Children
from .launchfile import RunSpec
from .machines import launcher_settings, machine_key
from .supervisor import (
    FAILURE_GRACE_S,
    RunFailed,
    SupervisorConfig,
    process_settings,
    process_summary,
)
from .watch import RunWatch

__all__ = ["MachineLauncher"]

log = logging.getLogger("machine")

SUPERVISOR_GONE_GRACE_S = 1.0
"""After the supervisor's machine leaves, how long a late `stop` still counts as a clean end."""
SUPERVISOR_WAIT_S = 300.0
"""Longest wait for the supervisor's machine to appear: a person may start it after this one."""


class MachineLauncher:
    """Starts and watches one machine's processes until the run's `stop`; use `run()`."""

    def __init__(self, spec: RunSpec, cfg: SupervisorConfig) -> None:
        if cfg.machine is None or cfg.machine == spec.supervisor:
            raise ValueError(
                f"a machine launcher runs a machine other than the supervisor's"
                f" ({spec.supervisor!r}), got {cfg.machine!r}"
            )
        self.spec = spec
        self.cfg = cfg
        self.machine: str = cfg.machine
        self.keys = RunKeys(spec.run)
        self.own, kids = launcher_settings(spec, cfg.machine, cfg.zenoh)
        self.children = Children(
            spec,
            spec.on(cfg.machine),
            process_settings(spec, kids, cfg.machine),
            cfg.echo_logs,
            log,
            cfg.pin,
        )
        self.watch = RunWatch(self.keys)
        self.stop_reason: str | None = None
        self.stopped = threading.Event()
        self.supervisor_seen = threading.Event()
        self.supervisor_gone = threading.Event()
        self.reported: set[str] = set()
        """Children whose death was already logged."""

    def _on_control(self, sample: zenoh.Sample) -> None:
        msg = self.watch.decode(sample, Control)
        if msg is not None and msg.kind == "stop" and msg.sender == "supervisor":
            self.stop_reason = msg.reason or "end of run"
            self.stopped.set()

    def _on_supervisor(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self.supervisor_seen.set()
            self.supervisor_gone.clear()
        else:
            self.supervisor_gone.set()

    def run(self) -> dict[str, Any]:
        """Runs until `stop`; returns what happened, or raises `RunFailed` (KeyboardInterrupt on SIGINT)."""
        machine = self.machine
        with zenoh.open(build_config(self.own)) as session:
            token = session.liveliness().declare_token(machine_key(self.keys, machine))
            session.liveliness().declare_subscriber(
                machine_key(self.keys, self.spec.supervisor), self._on_supervisor, history=True
            )
            self.watch.follow(session)
            session.declare_subscriber(self.keys.control, self._on_control)
            log.info(
                "machine %r of run %s: starting %s",
                machine,
                self.spec.run,
                [p.name for p in self.children.local],
            )
            try:
                self.children.spawn_all()
                self._watch()
            except BaseException:
                self.children.terminate(FAILURE_GRACE_S)
                self.children.done()
                raise
            self.children.stop(self.cfg.stop_timeout_s)
            self.children.done()
            token.undeclare()
        self._report_deaths("before the run's stop")
        codes = {c.name: c.proc.returncode for c in self.children.all}
        if self.stop_reason != "end of run":
            raise RunFailed(f"run {self.spec.run} stopped: {self.stop_reason}")
        bad = {n: code for n, code in codes.items() if code != 0}
        if bad:
            raise RunFailed(f"processes of machine {machine!r} did not exit cleanly: {bad}")
        return {
            "run": self.spec.run,
            "machine": machine,
            "processes": process_summary(self.spec, self.children, self.watch, machine),
            "restarts": dict(self.children.restarts),
            "stop": self.stop_reason,
        }

    def _report_deaths(self, when: str) -> None:
        """Logs each child that has exited with an error, once (a restartable one: `dead` does)."""
        for c in self.children.all:
            code = c.proc.poll()
            if self.spec.process(c.name).restart != "never":
                continue
            if c.name not in self.reported and code is not None and code != 0:
                self.reported.add(c.name)
                log.error("%s", self.children.death_report(c, when, self.watch.steps()))

    def _watch(self) -> None:
        t0 = time.monotonic()
        while not self.stopped.wait(0.02):
            self.children.tick_placement(time.monotonic())
            dead = self.children.dead()  # restarts what its policy restarts
            if dead is not None and self.spec.process(dead.name).restart != "never":
                # the supervisor ignores the token of a process that may come back: say it won't
                raise RunFailed(
                    self.children.death_report(dead, "before the run's stop", self.watch.steps())
                )
            self._report_deaths("before the run's stop")
            if self.supervisor_gone.is_set() and not self.stopped.wait(SUPERVISOR_GONE_GRACE_S):
                raise RunFailed(
                    f"the supervisor's machine {self.spec.supervisor!r} left the bus without"
                    " stopping the run"
                )
            if not self.supervisor_seen.is_set() and time.monotonic() - t0 > SUPERVISOR_WAIT_S:
                raise RunFailed(
                    f"the supervisor's machine {self.spec.supervisor!r} never showed up within"
                    f" {SUPERVISOR_WAIT_S:g} s (is `becca launch {self.spec.source} --machine"
                    f" {self.spec.supervisor}` running, and can it reach this machine?)"
                )

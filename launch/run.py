"""`becca run` and `becca launch`: a run's processes under the supervisor, with a summary at the end.

`becca run TASK` builds the run's launch description in code (`launchfile.default_spec`), `becca
launch FILE` reads it from a TOML file; both hand it to the supervisor, or, with `--machine` for
a machine other than the supervisor's, to that machine's launcher. The summary is printed at the
end; with --json the last line of stdout is one JSON object.
"""

from __future__ import annotations

import json
import logging
import signal
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tyro

from runtime.affinity import check_cpus
from runtime.zenoh_config import ZenohSettings
from schemas.errors import BeccaError

from .children import exit_text
from .launchfile import RunSpec
from .placement import describe_placement

__all__ = ["REMOVED_FLAGS", "RENAMED_FLAGS", "Launch", "Run", "format_summary"]

HARDWARE_READY_TIMEOUT_S = 180.0
"""Default wait for a hardware run's processes: the world announces itself once its vehicle
is in the air (an autopilot's estimator alone may take a minute after boot)."""
HARDWARE_STOP_TIMEOUT_S = 60.0
"""Grace for a hardware run's world process to land and disarm after `stop` before it is
terminated (PX4 SIH takes about 10 s from the lowest layer to disarmed; the MAVLink link's flight
timeout is 30 s)."""
MACHINES_READY_TIMEOUT_S = 120.0
"""Default wait for every process across machines: people start the machines one by one."""
RENAMED_FLAGS = {"--realtime": "--wall-clock"}
"""Flags of `becca run` that were renamed (issue 26: "realtime" named four things)."""
REMOVED_FLAGS = {
    "--one-zenoh-thread": "each loop process has one Zenoh thread by default now (issue 24)"
}
"""Flags of `becca run` that are gone, and why."""


@dataclass
class Run:
    """Run a task end to end: world, preprocessing, reward and agent, each its own process.

    Uses the embedded default bus (Zenoh peers on loopback, no router, no config) unless a Zenoh
    config file is given. Prints a summary; with --json the last line of stdout is JSON.
    """

    task: tyro.conf.Positional[str] = "grid1d"
    """Registered task to run (see `becca tasks`), or any Gymnasium environment:
    gym:EnvId, gym:MODULE:EnvId (MODULE is imported first, e.g. gym:minigrid:MiniGrid-Empty-5x5-v0)
    or with gymnasium.make's arguments, gym:FrozenLake-v1(map_name='8x8',is_slippery=False)."""
    env_arg: tyro.conf.UseAppendAction[tuple[str, ...]] = ()
    """A keyword argument of gymnasium.make for a gym: task, KEY=VALUE with VALUE a Python
    literal (a string needs quotes); repeat it for more: --env-arg "map_name='8x8'" --env-arg
    is_slippery=False. The run's task id then carries them, so its log says how to repeat it."""
    agent: str = "becca"
    """Agent: becca (the paper's agent), qlearn (tabular Q-learning, the textbook baseline) or
    random (the chance baseline)."""
    steps: int = 10_000
    """Steps to run."""
    seed: int = 0
    """Seed of the world and the agent: the same seed gives the same run."""
    run: str | None = None
    """Run id (key prefix becca/<run>); default: a fresh one."""
    json: bool = False
    """Print the summary as one JSON object on the last line of stdout."""
    zenoh_config: Path | None = None
    """Zenoh JSON5 config file used as-is by every process instead of the loopback default
    (so it should not name fixed listen ports); e.g. client mode to a router."""
    checkpoint: Path | None = None
    """Start the agent from this checkpoint file."""
    save: Path | None = None
    """Where the BECCA agent saves its checkpoint at the end of the run, e.g. for sim-to-hardware
    transfer (default: runs/<run>/agent.becca)."""
    save_every: int = 0
    """Also save the checkpoint every this many steps (0: only at the end)."""
    checkpoint_from: str | None = None
    """Start the agent from the checkpoint another run's agent serves on this key, e.g.
    becca/<sim-run>/agent/checkpoint (verified before use)."""
    vehicle: str | None = None
    """Hardware tasks (mavlink3d): the vehicle's MAVLink address, e.g. tcp:127.0.0.1:5760,
    udpin:0.0.0.0:14550 or /dev/ttyACM0."""
    period: float | None = None
    """Hardware tasks: seconds per agent step (default 1)."""
    progress: bool = True
    """Show a progress bar on stderr."""
    quiet: bool = False
    """Do not echo the processes' log lines."""
    record: Path | None = None
    """Record every message of the run to this MCAP file (starts the recorder process)."""
    rerun: bool = False
    """Stream the run live to a spawned Rerun viewer (starts the rerun process)."""
    rerun_serve: bool = False
    """Stream the run live to the Rerun web viewer served from this machine instead (no display
    needed; its URL is logged; the page lives as long as the run)."""
    rerun_web_port: int = 9090
    """Port of the web viewer's page for --rerun-serve."""
    rerun_host: str = "127.0.0.1"
    """Interface of the --rerun-serve viewer; any other than loopback lets other machines watch."""
    wall_clock: bool = False
    """MuJoCo worlds: step at wall-clock rate, one agent step per control_timestep seconds
    (default: as fast as the processes allow)."""
    trainer: str | None = None
    """Reward from a trainer as the reward stage: `web` (a page on localhost where a person
    clicks reward and punish) or `script:FILE` (a TOML schedule of clicks, see
    world_procs/trainer/script.py)."""
    trainer_port: int | None = None
    """Port of the trainer's page (default 8765; 0: any free one)."""
    trainer_host: str | None = None
    """Interface of the trainer's page (default 127.0.0.1); any other needs --trainer-token."""
    trainer_token: str | None = None
    """Secret the trainer's page must be opened with (/?token=SECRET)."""
    trainer_period: float | None = None
    """Seconds per step in a trainer run (default 0.5 with the page, 0 with a script)."""
    world_reward: bool = True
    """With --trainer: add the world's own reward to the clicks (--no-world-reward: clicks only)."""
    pin: bool = True
    """Pin the lockstep loop's processes to one free CPU, leased for the run (concurrent runs take
    different ones), where that is faster: the loop starts pinned and the launcher times its
    first seconds on that CPU and where the OS places it, by turns (1–2 s; its log says what
    it timed and kept; `becca bench loop` measures both placements; a run of fewer than 5,000
    steps is left to the OS untried). --no-pin: the OS always places them."""
    cpus: tuple[int, ...] = ()
    """Pin every process of the run, the recorder and viewer too, to these CPUs instead, e.g.
    `--cpus 0`."""

    def spec(self) -> RunSpec:
        """The run's launch description: the four roles and what the flags add to them."""
        from .launchfile import ProcessSpec, default_spec
        from .trainer_option import TrainerChoice, use_trainer

        agent_args: dict[str, Any] = {}
        if self.checkpoint:
            agent_args["checkpoint"] = str(self.checkpoint)
        if self.checkpoint_from:
            agent_args["checkpoint_from"] = self.checkpoint_from
        spec = default_spec(
            self._task(),
            self.agent,
            self.steps,
            self.seed,
            self.run,
            agent_args,
            self._world_args(),
        )
        if self.record is not None:
            spec.processes.append(
                ProcessSpec("recorder", "recorder.node", {"out": str(self.record)})
            )
        if self.rerun_serve:
            serve = {"serve": True, "web_port": self.rerun_web_port, "web_host": self.rerun_host}
            spec.processes.append(ProcessSpec("rerun", "recorder.rerun_node", serve))
        elif self.rerun:
            spec.processes.append(ProcessSpec("rerun", "recorder.rerun_node"))
        if self.wall_clock:
            spec.process("world").args["wall_clock"] = True
        use_trainer(
            spec,
            TrainerChoice(
                self.trainer,
                self.trainer_host,
                self.trainer_port,
                self.trainer_token,
                self.trainer_period,
                self.world_reward,
            ),
        )
        if self.cpus:
            try:
                check_cpus(self.cpus)
            except ValueError as e:
                raise BeccaError(str(e)) from None
            for p in spec.processes:
                p.args["cpus"] = list(self.cpus)
        if self.agent == "becca":
            save = self.save or Path("runs") / spec.run / "agent.becca"
            save.parent.mkdir(parents=True, exist_ok=True)
            spec.process("agent").args |= {"save_to": str(save), "save_every": self.save_every}
        return spec

    def _task(self) -> str:
        """The task id with the `--env-arg`s in it."""
        from world_procs.gym.task_id import with_env_args

        return with_env_args(self.task, self.env_arg, "--env-arg")

    def _world_args(self) -> dict[str, Any] | None:
        """The world process's vehicle flags for a hardware task; refuses them for a sim task."""
        from world_procs.registry import HARDWARE_TASKS

        if self.task not in HARDWARE_TASKS:
            if self.vehicle is not None or self.period is not None:
                raise BeccaError(
                    f"--vehicle and --period are for hardware tasks, not {self.task!r}"
                )
            return None
        if self.vehicle is None:
            raise BeccaError(f"{self.task} flies a vehicle: give its address with --vehicle")
        return {"vehicle": self.vehicle} | ({} if self.period is None else {"period": self.period})

    def main(self) -> int:
        """Runs the task under the supervisor; returns the exit code."""
        from world_procs.registry import HARDWARE_TASKS

        spec = self.spec()
        ready = HARDWARE_READY_TIMEOUT_S if self.task in HARDWARE_TASKS else None
        return supervise(
            spec, self.zenoh_config, self.progress, self.quiet, self.json, None, ready, self.pin
        )


@dataclass
class Launch:
    """Run the processes listed in a TOML launch file (see launch/launchfile.py for the format)."""

    file: tyro.conf.Positional[Path]
    """The launch file."""
    steps: int | None = None
    """Override the file's step count."""
    seed: int | None = None
    """Override the file's seed."""
    json: bool = False
    """Print the summary as one JSON object on the last line of stdout."""
    zenoh_config: Path | None = None
    """Zenoh JSON5 config file used by every process instead of the loopback default."""
    progress: bool = True
    """Show a progress bar on stderr."""
    quiet: bool = False
    """Do not echo the processes' log lines."""
    record: Path | None = None
    """Record every message of the run to this MCAP file (starts the recorder process)."""
    machine: str | None = None
    """Start only this machine's processes (a [machine.NAME] of the file), on its endpoints; run
    it on every machine. Default: every process here, on the loopback default."""
    ready_timeout_s: float | None = None
    """Longest wait for every process to be alive (default: 30 s, or 120 s with --machine)."""
    pin: bool = True
    """Pin this machine's lockstep processes to one free CPU, leased for the run, where the run
    times faster that way (see `becca run --help`; a machine whose loop has no world leaves it
    to the OS); --no-pin lets the OS place them. A process's own `cpus` in the file wins."""

    def spec(self) -> RunSpec:
        """The file's run, with the command line's overrides and recorder."""
        from .launchfile import ProcessSpec, load

        spec = load(self.file, {"steps": self.steps, "seed": self.seed})
        if self.machine is not None:
            self._check_machine(spec)
        if self.record is not None:
            spec.processes.append(
                ProcessSpec("recorder", "recorder.node", {"out": str(self.record)}, spec.supervisor)
            )
        for p in spec.processes:
            if p.module == "recorder.node":
                p.args.setdefault("launch_file", str(self.file))
        return spec

    def _check_machine(self, spec: RunSpec) -> None:
        """Refuses `--machine` where the machines could not agree on the run."""
        from .launchfile import LaunchError

        spec.machine(str(self.machine))
        if not spec.run_named:
            raise LaunchError(
                f"{self.file}: launching across machines needs a fixed run id, so every machine"
                ' joins the same run: add `name = "..."` to [run]'
            )
        if self.record is not None and self.machine != spec.supervisor:
            raise LaunchError(
                f"--record starts the recorder on the supervisor's machine {spec.supervisor!r}:"
                f" give it there, or add a [process.recorder] with machine = {self.machine!r}"
                f" to {self.file}"
            )

    def main(self) -> int:
        """Runs the file's processes (this machine's, with --machine); returns the exit code."""
        from world_procs.registry import HARDWARE_TASKS

        spec = self.spec()
        ready = self.ready_timeout_s
        if ready is None and spec.task in HARDWARE_TASKS:
            ready = HARDWARE_READY_TIMEOUT_S
        return supervise(
            spec,
            self.zenoh_config,
            self.progress,
            self.quiet,
            self.json,
            self.machine,
            ready,
            self.pin,
        )


def supervise(
    spec: RunSpec,
    zenoh_config: Path | None,
    progress: bool,
    quiet: bool,
    as_json: bool,
    machine: str | None = None,
    ready_timeout_s: float | None = None,
    pin: bool = True,
) -> int:
    """Runs `spec` under the supervisor, or `machine`'s launcher; prints the summary.

    Returns:
        0 when the run completed, 1 when it failed (the reason is logged), 130 when interrupted.
    """
    from .supervisor import RunFailed, Supervisor, SupervisorConfig

    zs = ZenohSettings(config_file=zenoh_config) if zenoh_config else None
    cfg = SupervisorConfig(
        zenoh=zs,
        progress=progress,
        echo_logs=not quiet,
        machine=machine,
        pin="measured" if pin else "never",
    )
    if ready_timeout_s is not None:
        cfg.ready_timeout_s = ready_timeout_s
    elif machine is not None:
        cfg.ready_timeout_s = MACHINES_READY_TIMEOUT_S
    from world_procs.registry import HARDWARE_TASKS

    if spec.task in HARDWARE_TASKS:
        cfg.stop_timeout_s = HARDWARE_STOP_TIMEOUT_S
    # a service manager, ssh or `kill` stops a launcher with SIGTERM: stop its processes as on
    # Ctrl-C instead of leaving them running as orphans
    signal.signal(signal.SIGTERM, _interrupt)
    runner: Any
    if machine is not None and machine != spec.supervisor:
        from .machine_launcher import MachineLauncher

        runner, role, stopped = MachineLauncher(spec, cfg), "machine", "this machine's processes"
    else:
        runner, role, stopped = Supervisor(spec, cfg), "supervisor", "every process"
    log = logging.getLogger(role)
    try:
        result = runner.run()
    except RunFailed as e:
        log.error("run failed: %s", e)
        return 1
    except KeyboardInterrupt:
        log.warning("interrupted; %s stopped", stopped)
        return 130
    if as_json:
        print(json.dumps(result))
    elif role == "machine":
        print(f"run {result['run']}: machine {result['machine']} done ({result['stop']})")
    else:
        print(format_summary(result))
    return 0


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def format_summary(s: dict[str, Any]) -> str:
    """The supervisor's summary of a run, for people."""
    score = "n/a" if s["score"] is None else f"{s['score']:+.4f}"
    procs = ", ".join(f"{p['name']}={p['pid']}" for p in s["processes"])
    rejected = {n: sum(c.values()) for n, c in s["rejected"].items() if c}
    t = s.get("trainer")
    mean = "n/a" if s["mean_reward"] is None else f"{s['mean_reward']:+.4f}"
    unclean = [p for p in s["processes"] if p["exit_code"] not in (0, None)]  # None: elsewhere
    return (
        f"run {s['run']}: {s['task']} with agent {s['agent']}, {s['steps']} steps, seed {s['seed']}\n"
        f"  score (mean reward, last quarter) {score}   mean reward {mean}\n"
        f"  {s['steps_per_s']:.0f} steps/s, first step {s['first_step_s']:.2f} s after launch, {s['wall_s']:.1f} s in all\n"
        f"  processes: {procs}\n"
        + (f"  the loop: {describe_placement(s['placement'])}\n" if s.get("placement") else "")
        + f"  rejected messages: {rejected or 'none'}"
        + (f"\n  trainer: clicks {t['clicks']}, refused {t['rejected_clicks']}" if t else "")
        + (f"\n  agent checkpoint: {s['checkpoint']}" if s.get("checkpoint") else "")
        + "".join(
            f"\n  warning: process {p['name']} (pid {p['pid']}) {exit_text(p['exit_code'])}"
            " after the last step (the log above has its last lines)"
            for p in unclean
        )
    )

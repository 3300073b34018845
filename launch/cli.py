"""The `becca` command line: run, launch, router, status, bench, checkpoint.

Each subcommand is a dataclass whose field docstrings are its `--help`. Heavy modules are
imported inside the command that needs them, so `becca --help` stays instant.
"""

from __future__ import annotations

import json
import logging
import signal
import sys
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro

from runtime.zenoh_config import ZenohSettings
from schemas.errors import BeccaError


@dataclass
class Run:
    """Run a task end to end: world, preprocessing, reward and agent, each its own process.

    Uses the embedded default bus (Zenoh peers on loopback, no router, no config) unless a Zenoh
    config file is given. Prints a summary; with --json the last line of stdout is JSON.
    """

    world: tyro.conf.Positional[str] = "grid1d"
    """Registered task to run (see `becca tasks`)."""
    agent: str = "becca"
    """Agent: becca (the paper's agent) or random (the chance baseline)."""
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
    """Where the BECCA agent saves its checkpoint at the end of the run (default: runs/<run>/agent.becca)."""
    save_every: int = 0
    """Also save the checkpoint every this many steps (0: only at the end)."""
    checkpoint_out: Path | None = None
    """Same as --save: where the trained agent's checkpoint goes (for sim-to-hardware transfer)."""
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
    realtime: bool = False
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


@dataclass
class Router:
    """Run a Zenoh router: the meeting point of machines that cannot reach each other directly.

    Stays up until SIGINT or SIGTERM and logs every session that connects or leaves, and every
    process of a run that comes and goes. Name it in a launch file as `[run] router = [...]`.
    """

    listen: tuple[str, ...] = ()
    """Endpoints to listen on (default: the --launch file's `[run] router`, else tcp/0.0.0.0:7447)."""
    connect: tuple[str, ...] = ()
    """Other routers to connect to."""
    zenoh_config: Path | None = None
    """Zenoh JSON5 config file applied first (e.g. TLS); the flags above replace its endpoints."""
    launch: Path | None = None
    """A launch file with [auth] and/or [tls]: accept only its users, and let each publish only
    under its own process's keys (the access policy generated from the file); with [tls], listen
    with the run's router certificate and require one of the run's CA from every session."""


@dataclass
class Status:
    """List the live processes of runs on the bus, with their latest stats (like `dora top`).

    Reads the liveliness tokens `becca/<run>/@alive/<process>` and each process's stats stream
    for --wait seconds, then prints one row per process.
    """

    run: str | None = None
    """Only this run (default: every run seen)."""
    connect: tuple[str, ...] = ()
    """Endpoints to connect to: a machine's `listen` endpoint of the launch file, or the router."""
    mode: Literal["peer", "client"] = "peer"
    """Zenoh mode of the status session (client: through a router)."""
    wait: float = 1.5
    """Seconds to listen for tokens and stats (processes send stats twice a second)."""
    json: bool = False
    """Print the processes as one JSON object instead of a table."""
    launch: Path | None = None
    """Join as a process of this launch file's --machine would (its endpoints, its TLS
    certificates) instead of --connect; --run defaults to the file's run."""
    machine: str | None = None
    """With --launch: the machine to join as (default: the supervisor's)."""
    cfg: tuple[str, ...] = ()
    """Zenoh config overrides KEY:VALUE (JSON5 value), e.g. TLS certificate paths."""


@dataclass
class Certs:
    """Make a CA and a certificate per machine for a TLS run (`[tls]` in the launch file).

    Writes ca.pem, ca.key and NAME.pem, NAME.key per machine into OUT (an existing CA there is
    kept). Copy ca.pem and a machine's own pair to each machine; keep ca.key private.
    """

    out: tyro.conf.Positional[Path]
    """Folder for the certificates."""
    machine: tuple[str, ...] = ()
    """Machines as NAME or NAME=HOST,HOST (hosts the certificate names besides localhost)."""
    launch: Path | None = None
    """Take the machines, and the hosts of their listen endpoints, from this launch file (with
    [tls] and a `[run] router`, also router.pem/router.key for `becca router`); with its [auth]
    table, also write a password for each of its users into the file it names."""


@dataclass
class BenchLoop:
    """Steps/s of grid1d with the random agent: in one process, over Zenoh, and a raw Zenoh ping-pong."""

    steps: int = 5_000
    """Steps of each measurement."""
    json: bool = False
    """Print the numbers as JSON on the last line."""


@dataclass
class BenchAgent:
    """In-process agent speed, learning over seeds, and memory flatness on long runs."""

    seeds: int = 5
    """Seeds averaged per learning score."""
    steps: int = 30_000
    """Steps per learning run."""
    memory: bool = True
    """Measure memory at step 100,000 and 1,000,000 of one long run (takes minutes)."""
    modes: bool = True
    """Also score grid1d with reactive and deliberative selection switched on and off."""


@dataclass
class BenchSuite:
    """Every reward task with the BECCA agent, the random agent and the oracle; the breadth score.

    Prints the table (agent, random and oracle scores, normalised score, adequate) and writes
    suite.json, suite.md and curves.png under --out. See launch/bench_suite.py.
    """

    steps: int = 30_000
    """Steps per run."""
    seeds: int = 1
    """Seeds per task and agent."""
    worlds: tuple[str, ...] = ()
    """Tasks to run (default: every registered task)."""
    in_process: bool = False
    """Run without the bus (fast); by default the BECCA and random runs go over the bus."""
    out: Path = Path("runs/suite")
    """Folder for suite.json, suite.md and curves.png."""


@dataclass
class BenchWorld:
    """Agent steps/s of one world: alone in-process, and in a multi-process lockstep run.

    Rendering is on as in any run (camera worlds render every step); the random agent acts.
    See launch/bench_world.py.
    """

    world: tyro.conf.Positional[str]
    """Registered task to measure."""
    steps: int = 2000
    """Agent steps of each measurement."""
    seed: int = 0
    """Seed of the world and the random agent."""
    json: bool = False
    """Print the result as one JSON object."""


@dataclass
class Render:
    """Render an episode of a MuJoCo world to a GIF (oracle or random policy), for the README.

    See launch/render_gif.py.
    """

    world: tyro.conf.Positional[str]
    """Registered MuJoCo task to render."""
    out: Path
    """The GIF to write, e.g. docs/arm3d.gif."""
    steps: int = 60
    """Agent steps, one frame each."""
    policy: Literal["oracle", "random"] = "oracle"
    """Who acts: the task's oracle or the random agent."""
    seed: int = 0
    """Seed of the world (and the random agent)."""
    size: int = 200
    """Side of the view, pixels (a camera world's own frame is drawn beside it)."""
    fps: float = 5.0
    """Frames per second of the GIF."""


@dataclass
class BenchFeatures:
    """Features the feature creator learns from natural photos (vision) and speech (audio).

    Writes <task>_features.png under --out: the features per level, drawn in pixel or spectral
    space; with --rrd, the same pictures as images in a Rerun recording. See
    launch/bench_features.py.
    """

    task: tuple[Literal["vision", "audio"], ...] = ("vision", "audio")
    """Tasks to run."""
    steps: int = 20_000
    """Sensor vectors fed to the feature creator per task."""
    out: Path = Path("runs/features")
    """Folder for <task>_features.png."""
    rrd: Path | None = None
    """Also write the pictures, as images per task and level, to this Rerun recording."""


@dataclass
class CheckpointInspect:
    """Print a checkpoint's metadata and model sizes."""

    file: tyro.conf.Positional[Path]
    """The checkpoint file."""


@dataclass
class Tasks:
    """List the registered tasks."""


@dataclass
class BenchRecord:
    """Messages/s and MB/s the recorder keeps and loses at grid1d's loop rate, with a camera."""

    steps: int = 5_000
    """Steps of each run."""
    fps: float = 30.0
    """Frame rate of the 320×240 RGB camera-like stream beside the loop (0: no camera run)."""
    keep: Path | None = None
    """Keep the logs in this folder (default: removed after)."""


@dataclass
class LogInfo:
    """Print an MCAP log's channels, message counts, duration, gaps, metadata and attachments."""

    file: tyro.conf.Positional[Path]
    """The MCAP log (a truncated or damaged one is read as far as it goes)."""
    json: bool = False
    """Print the information as one JSON object."""


@dataclass
class LogEcho:
    """Print the decoded messages of an MCAP log, one per line."""

    file: tyro.conf.Positional[Path]
    """The MCAP log."""
    key: str = "**"
    """Key expression of the channels to print, e.g. becca/demo/reward/reward or **/reward."""
    limit: int = 0
    """Print at most this many messages (0: all)."""
    arrays: bool = False
    """Print array values in full (default: dtype, shape and the first values)."""


@dataclass
class LogRepair:
    """Write a complete copy of a truncated or damaged MCAP log: every readable chunk."""

    file: tyro.conf.Positional[Path]
    """The damaged log."""
    out: Path | None = None
    """Where to write the copy (default: FILE.repaired.mcap beside FILE)."""


@dataclass
class Replay:
    """Replay an MCAP log onto the bus (--bus), or convert it to a Rerun recording (--rrd)."""

    file: tyro.conf.Positional[Path]
    """The MCAP log."""
    bus: bool = False
    """Republish the messages onto Zenoh with their original timing scaled by --rate."""
    rrd: Path | None = None
    """Convert the log into this Rerun .rrd file."""
    spawn: bool = False
    """Show the log in a spawned Rerun viewer (needs a display)."""
    serve: bool = False
    """Serve the log in the Rerun web viewer on --web-port until interrupted."""
    web_port: int = 9090
    """Port of the web viewer for --serve."""
    rate: float = 1.0
    """Playback speed factor (2: twice as fast); 0: as fast as possible, nothing dropped."""
    loop: bool = False
    """Start again from the beginning at the end (until interrupted)."""
    start: float = 0.0
    """Skip the first S seconds of the log."""
    duration: float = 0.0
    """Replay only D seconds from --start (0: to the end)."""
    keys: str = "**"
    """Key expression of the channels to replay."""
    remap: tuple[str, ...] = ()
    """Key prefix rewrites FROM=TO, e.g. becca/old/world=becca/new/world."""
    run: str | None = None
    """Replay as run ID: rewrites becca/<old>/ keys and the messages' run field."""
    wait_subscribers_s: float = 0.0
    """Before replaying, wait up to this long until every key has a subscriber."""
    zenoh_config: Path | None = None
    """Zenoh JSON5 config file for the replay session (default: peer on loopback)."""
    connect: tuple[str, ...] = ()
    """Zenoh endpoints to connect to, e.g. tcp/127.0.0.1:7447."""


@dataclass
class VehicleSim:
    """A MAVLink 2 vehicle simulator (ArduCopter or PX4) for tests: `becca vehicle-sim --help`.

    Its options are those of `python -m bridge.vehicle_sim` (--listen tcpin:HOST:PORT or
    udpin:HOST:PORT, --autopilot, --estimator-delay-s, --arm-delay-s, dynamics, --mute-after-s).
    """


Command = (
    Annotated[Run, tyro.conf.subcommand("run")]
    | Annotated[Launch, tyro.conf.subcommand("launch")]
    | Annotated[Router, tyro.conf.subcommand("router")]
    | Annotated[Status, tyro.conf.subcommand("status")]
    | Annotated[Certs, tyro.conf.subcommand("certs")]
    | Annotated[BenchLoop, tyro.conf.subcommand("bench-loop")]
    | Annotated[BenchAgent, tyro.conf.subcommand("bench-agent")]
    | Annotated[BenchSuite, tyro.conf.subcommand("bench-suite")]
    | Annotated[BenchWorld, tyro.conf.subcommand("bench-world")]
    | Annotated[Render, tyro.conf.subcommand("render")]
    | Annotated[BenchFeatures, tyro.conf.subcommand("bench-features")]
    | Annotated[CheckpointInspect, tyro.conf.subcommand("checkpoint-inspect")]
    | Annotated[Tasks, tyro.conf.subcommand("tasks")]
    | Annotated[BenchRecord, tyro.conf.subcommand("bench-record")]
    | Annotated[LogInfo, tyro.conf.subcommand("log-info")]
    | Annotated[LogEcho, tyro.conf.subcommand("log-echo")]
    | Annotated[LogRepair, tyro.conf.subcommand("log-repair")]
    | Annotated[Replay, tyro.conf.subcommand("replay")]
    | Annotated[VehicleSim, tyro.conf.subcommand("vehicle-sim")]
)

_TWO_WORD = {"bench", "checkpoint", "log"}
HARDWARE_READY_TIMEOUT_S = 180.0
"""Default wait for a hardware run's processes: the world announces itself once its vehicle
is in the air (an autopilot's estimator alone may take a minute after boot)."""
MACHINES_READY_TIMEOUT_S = 120.0
"""Default wait for every process across machines: people start the machines one by one."""


def _supervise(
    spec,
    zenoh_config: Path | None,
    progress: bool,
    quiet: bool,
    as_json: bool,
    machine: str | None = None,
    ready_timeout_s: float | None = None,
) -> int:
    from .supervisor import RunFailed, Supervisor, SupervisorConfig

    zs = ZenohSettings(config_file=zenoh_config) if zenoh_config else None
    cfg = SupervisorConfig(zenoh=zs, progress=progress, echo_logs=not quiet, machine=machine)
    if ready_timeout_s is not None:
        cfg.ready_timeout_s = ready_timeout_s
    elif machine is not None:
        cfg.ready_timeout_s = MACHINES_READY_TIMEOUT_S
    # a service manager, ssh or `kill` stops a launcher with SIGTERM: stop its processes as on
    # Ctrl-C instead of leaving them running as orphans
    signal.signal(signal.SIGTERM, _interrupt)
    if machine is not None and machine != spec.supervisor:
        from .machine_agent import MachineAgent

        runner, role, stopped = MachineAgent(spec, cfg), "machine", "this machine's processes"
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
        print(_format_summary(result))
    return 0


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _format_summary(s: dict) -> str:
    score = "n/a" if s["score"] is None else f"{s['score']:+.4f}"
    procs = ", ".join(f"{p['name']}={p['pid']}" for p in s["processes"])
    rejected = {n: sum(c.values()) for n, c in s["rejected"].items() if c}
    t = s.get("trainer")
    return (
        f"run {s['run']}: {s['world']} with agent {s['agent']}, {s['steps']} steps, seed {s['seed']}\n"
        f"  score (mean reward, last quarter) {score}   mean reward {s['mean_reward']:+.4f}\n"
        f"  {s['steps_per_s']:.0f} steps/s, first step {s['first_step_s']:.2f} s after launch, {s['wall_s']:.1f} s in all\n"
        f"  processes: {procs}\n"
        f"  rejected messages: {rejected or 'none'}"
        + (f"\n  trainer: clicks {t['clicks']}, refused {t['rejected_clicks']}" if t else "")
        + (f"\n  agent checkpoint: {s['checkpoint']}" if s.get("checkpoint") else "")
    )


def _check_machine(spec, cmd: Launch) -> None:
    """Refuses `--machine` where the machines could not agree on the run."""
    from .launchfile import LaunchError

    spec.machine(cmd.machine)
    if not spec.run_named:
        raise LaunchError(
            f"{cmd.file}: launching across machines needs a fixed run id, so every machine"
            ' joins the same run: add `name = "..."` to [run]'
        )
    if cmd.record is not None and cmd.machine != spec.supervisor:
        raise LaunchError(
            f"--record starts the recorder on the supervisor's machine {spec.supervisor!r}:"
            f" give it there, or add a [process.recorder] with machine = {cmd.machine!r}"
            f" to {cmd.file}"
        )


def _hardware_args(cmd: Run) -> dict[str, object] | None:
    """The world process's vehicle flags for a hardware task; refuses them for a sim task."""
    from world_procs.registry import HARDWARE_TASKS

    if cmd.world not in HARDWARE_TASKS:
        if cmd.vehicle is not None or cmd.period is not None:
            raise BeccaError(f"--vehicle and --period are for hardware tasks, not {cmd.world!r}")
        return None
    if cmd.vehicle is None:
        raise BeccaError(f"{cmd.world} flies a vehicle: give its address with --vehicle")
    return {"vehicle": cmd.vehicle} | ({} if cmd.period is None else {"period": cmd.period})


def _hardware_ready_timeout(task: str) -> float | None:
    """A longer wait for a hardware task's processes (its world first takes off), else None."""
    from world_procs.registry import HARDWARE_TASKS

    return HARDWARE_READY_TIMEOUT_S if task in HARDWARE_TASKS else None


def dispatch(cmd: object) -> int:
    """Runs one parsed subcommand; returns the exit code."""
    from .launchfile import ROUTER, LaunchError, ProcessSpec, default_spec, load

    if isinstance(cmd, Run):
        agent_args = {}
        if cmd.checkpoint:
            agent_args["checkpoint"] = str(cmd.checkpoint)
        if cmd.checkpoint_from:
            agent_args["checkpoint_from"] = cmd.checkpoint_from
        world_args = _hardware_args(cmd)
        spec = default_spec(
            cmd.world, cmd.agent, cmd.steps, cmd.seed, cmd.run, agent_args, world_args
        )
        if cmd.record is not None:
            spec.processes.append(
                ProcessSpec("recorder", "recorder.node", {"out": str(cmd.record)})
            )
        if cmd.rerun:
            spec.processes.append(ProcessSpec("rerun", "recorder.rerun_node"))
        if cmd.realtime:
            spec.process("world").args["realtime"] = True
        from .trainer_option import TrainerChoice, use_trainer

        use_trainer(
            spec,
            TrainerChoice(
                cmd.trainer,
                cmd.trainer_host,
                cmd.trainer_port,
                cmd.trainer_token,
                cmd.trainer_period,
                cmd.world_reward,
            ),
        )
        if cmd.agent == "becca":
            save = cmd.save or cmd.checkpoint_out or Path("runs") / spec.run / "agent.becca"
            save.parent.mkdir(parents=True, exist_ok=True)
            spec.process("agent").args |= {"save_to": str(save), "save_every": cmd.save_every}
        ready = HARDWARE_READY_TIMEOUT_S if world_args else None
        return _supervise(
            spec, cmd.zenoh_config, cmd.progress, cmd.quiet, cmd.json, ready_timeout_s=ready
        )
    if isinstance(cmd, Launch):
        spec = load(cmd.file, {"steps": cmd.steps, "seed": cmd.seed})
        if cmd.machine is not None:
            _check_machine(spec, cmd)
        if cmd.record is not None:
            spec.processes.append(
                ProcessSpec("recorder", "recorder.node", {"out": str(cmd.record)}, spec.supervisor)
            )
        for p in spec.processes:
            if p.module == "recorder.node":
                p.args.setdefault("launch_file", str(cmd.file))
        return _supervise(
            spec,
            cmd.zenoh_config,
            cmd.progress,
            cmd.quiet,
            cmd.json,
            cmd.machine,
            cmd.ready_timeout_s or _hardware_ready_timeout(spec.task),
        )
    if isinstance(cmd, Router):
        from .router import run_router

        spec = load(cmd.launch) if cmd.launch is not None else None
        listen = cmd.listen or (spec.router if spec else ()) or ("tcp/0.0.0.0:7447",)
        settings = ZenohSettings("router", cmd.connect, listen, False, cmd.zenoh_config)
        if spec is not None:
            from .router_config import router_settings

            settings = router_settings(spec, settings)
        return run_router(settings)
    if isinstance(cmd, Status):
        from .status import format_table, gather

        run = cmd.run
        if cmd.launch is not None:
            from .machines import machine_settings

            spec = load(cmd.launch)
            from .auth import STATUS_USER, as_user

            _, settings = machine_settings(spec, cmd.machine or spec.supervisor)
            settings = as_user(spec, settings, STATUS_USER)
            settings.cfg += cmd.cfg
            run = run or spec.run
        else:
            settings = ZenohSettings(
                cmd.mode, cmd.connect, multicast=None if not cmd.connect else False, cfg=cmd.cfg
            )
        rows = gather(settings, run, cmd.wait)
        print(json.dumps({"processes": rows}) if cmd.json else format_table(rows))
        return 0
    if isinstance(cmd, Certs):
        from .certs import make_certs
        from .machines import hosts_of

        machines: dict[str, list[str]] = {}
        if cmd.launch is not None:
            spec = load(cmd.launch)
            machines = {name: hosts_of(m.listen) for name, m in spec.machines.items()}
            if spec.tls_ca is not None and spec.router:
                machines[ROUTER] = hosts_of(spec.router)  # clients check the router's name
        for item in cmd.machine:
            name, _, hosts = item.partition("=")
            machines[name] = [h for h in hosts.split(",") if h]
        if not machines:
            raise LaunchError("becca certs: name the machines (--machine NAME) or --launch FILE")
        for path in make_certs(cmd.out, machines):
            print(path)
        if cmd.launch is not None and spec.passwords is not None:
            from .auth import make_passwords

            print(make_passwords(spec))
        return 0
    if isinstance(cmd, BenchLoop):
        from .bench_loop import bench_loop

        result = bench_loop(cmd.steps)
        if cmd.json:
            print(json.dumps(result))
        return 0
    if isinstance(cmd, BenchAgent):
        from agent_proc.bench import bench_agent

        bench_agent(
            seeds=cmd.seeds,
            steps=cmd.steps,
            memory_steps=None if not cmd.memory else (100_000, 1_000_000),
            compare_modes=cmd.modes,
        )
        return 0
    if isinstance(cmd, BenchSuite):
        from .bench_suite import bench_suite

        result = bench_suite(cmd.steps, cmd.seeds, cmd.worlds, cmd.in_process, cmd.out)
        return 1 if result["failures"] else 0
    if isinstance(cmd, BenchFeatures):
        from .bench_features import bench_features

        bench_features(cmd.task, cmd.steps, cmd.out, rrd=cmd.rrd)
        return 0
    if isinstance(cmd, CheckpointInspect):
        from agent_proc import format_inspection, inspect_checkpoint

        print(format_inspection(inspect_checkpoint(cmd.file)))
        return 0
    if isinstance(cmd, Tasks):
        from world_procs.registry import HARDWARE_TASKS, names

        print("\n".join(names() + [f"{t} (hardware: --vehicle)" for t in HARDWARE_TASKS]))
        return 0
    if isinstance(cmd, BenchWorld):
        from .bench_world import bench_world

        result = bench_world(cmd.world, cmd.steps, cmd.seed)
        print(json.dumps(result) if cmd.json else "  ".join(f"{k} {v}" for k, v in result.items()))
        return 0
    if isinstance(cmd, Render):
        from .render_gif import render_gif

        print(
            json.dumps(
                render_gif(cmd.world, cmd.out, cmd.steps, cmd.policy, cmd.seed, cmd.size, cmd.fps)
            )
        )
        return 0
    if isinstance(cmd, BenchRecord):
        from recorder.bench import bench_record

        bench_record(cmd.steps, cmd.fps, cmd.keep)
        return 0
    if isinstance(cmd, LogInfo | LogEcho | LogRepair | Replay):
        from recorder.commands import run_command

        return run_command(cmd)
    raise AssertionError(f"unhandled command {cmd!r}")


def _group_help(group: str) -> str:
    """The commands of a two-word group (`becca bench`), with their one-line summaries."""
    lines = [f"usage: becca {group} COMMAND [--help]", "", "commands:"]
    for option in typing.get_args(Command):
        cls, *meta = typing.get_args(option)
        name = next(m.name for m in meta if getattr(m, "name", None))
        if name.startswith(f"{group}-"):
            summary = (cls.__doc__ or "").strip().splitlines()[0]
            lines.append(f"  {name.removeprefix(group + '-'):<10} {summary}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `becca` command."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in _TWO_WORD and (len(args) == 1 or args[1].startswith("-")):
        asked = args[1:2] in (["-h"], ["--help"])
        print(_group_help(args[0]), file=sys.stdout if asked else sys.stderr)
        sys.exit(0 if asked else 2)
    if args[:1] == ["vehicle-sim"]:  # the simulator parses its own options
        from bridge.vehicle_sim import main as vehicle_sim

        sys.exit(vehicle_sim(args[1:]))
    if len(args) >= 2 and args[0] in _TWO_WORD and not args[1].startswith("-"):
        args = [f"{args[0]}-{args[1]}", *args[2:]]  # `becca bench loop` reads as `bench-loop`
    logging.basicConfig(
        level=logging.INFO,
        format="%(asctime)s.%(msecs)03d %(name)s %(levelname)s %(message)s",
        datefmt="%H:%M:%S",
    )
    cmd = tyro.cli(Command, args=args, prog="becca", description=__doc__)
    try:
        code = dispatch(cmd)
    except BeccaError as e:
        print(f"becca: error: {e}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    main()

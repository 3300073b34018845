"""The `becca` command line: it only wires the commands the packages define.

Each command is a dataclass beside the feature it runs (its field docstrings are its `--help`,
its `main()` runs it and returns the exit code; `main`, not `run`, since `becca run` and
`becca replay` have a `--run` flag): `Run` and `Launch` in `launch/run.py`, `Router`, `Status`
and `Certs` in their modules, `Tasks` in `world_procs/registry.py`, `Check` in
`world_procs/check.py`, the checkpoint command in `agent_proc/checkpoint.py`, the log and replay
commands in `recorder/commands.py`, the vehicle simulator's in `mavlink/commands.py`, the
benchmarks and `render` in `launch/bench/`. tyro nests the groups (`becca bench loop`, `becca
log info`). A command imports the heavy packages it needs (MuJoCo, Gymnasium, Rerun, pymavlink,
matplotlib) only when it runs.
"""

from __future__ import annotations

import logging
import sys
from typing import Annotated, Any

import tyro

from agent_proc.checkpoint import CheckpointCommand
from mavlink.commands import VehicleSimCommand
from recorder.commands import LogEcho, LogInfo, LogRepair, Replay
from runtime.renamed_flags import refuse_renamed_flags
from schemas.errors import BeccaError
from world_procs.check import Check
from world_procs.registry import Tasks

from .bench.agent import BenchAgent
from .bench.features import BenchFeatures
from .bench.loop import BenchLoop
from .bench.record import BenchRecord
from .bench.render import Render
from .bench.restart import BenchRestart
from .bench.suite import BenchSuite
from .bench.world import BenchWorld
from .certs import Certs
from .router import Router
from .run import REMOVED_FLAGS as RUN_REMOVED_FLAGS
from .run import RENAMED_FLAGS as RUN_RENAMED_FLAGS
from .run import Launch, Run
from .status import Status

__all__ = ["Command", "main"]

sub = tyro.conf.subcommand

Bench = (
    Annotated[BenchLoop, sub("loop")]
    | Annotated[BenchAgent, sub("agent")]
    | Annotated[BenchSuite, sub("suite")]
    | Annotated[BenchWorld, sub("world")]
    | Annotated[BenchFeatures, sub("features")]
    | Annotated[BenchRecord, sub("record")]
    | Annotated[BenchRestart, sub("restart")]
)
"""`becca bench ...`: the benchmarks (launch/bench/)."""
Log = (
    Annotated[LogInfo, sub("info")]
    | Annotated[LogEcho, sub("echo")]
    | Annotated[LogRepair, sub("repair")]
)
"""`becca log ...`: MCAP logs (recorder/)."""

Command = (
    Annotated[Run, sub("run")]
    | Annotated[Launch, sub("launch")]
    | Annotated[Router, sub("router")]
    | Annotated[Status, sub("status")]
    | Annotated[Certs, sub("certs")]
    | Annotated[Tasks, sub("tasks")]
    | Annotated[Check, sub("check")]
    | Annotated[CheckpointCommand, sub("checkpoint")]
    | Annotated[Bench, sub("bench", description="Benchmarks: speed, breadth, features, recording.")]
    | Annotated[Render, sub("render")]
    | Annotated[Log, sub("log", description="Read, print and repair MCAP logs.")]
    | Annotated[Replay, sub("replay")]
    | Annotated[VehicleSimCommand, sub("vehicle-sim")]
)
"""Every `becca` command."""
RENAMED_FLAGS: dict[str, dict[str, str]] = {"run": RUN_RENAMED_FLAGS}
"""Command → its flags that were renamed (old → new), so an old command line is told the new name."""
REMOVED_FLAGS: dict[str, dict[str, str]] = {"run": RUN_REMOVED_FLAGS}
"""Command → its flags that are gone (flag → why), so an old command line is told why."""
DESCRIPTION = (
    "BECCA, a general reinforcement-learning agent, as a distributed system: run a task's"
    " processes (run, launch), across machines (router, status, certs), check and list tasks,"
    " benchmark, record and replay. Every command has --help."
)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `becca` command."""
    logging.basicConfig(
        level=logging.INFO,
        format="%(asctime)s.%(msecs)03d %(name)s %(levelname)s %(message)s",
        datefmt="%H:%M:%S",
    )
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] in RENAMED_FLAGS:
        refuse_renamed_flags(
            f"becca {args[0]}", RENAMED_FLAGS[args[0]], args[1:], REMOVED_FLAGS.get(args[0])
        )
    cmd: Any = tyro.cli(Command, args=args, prog="becca", description=DESCRIPTION)
    try:
        code = cmd.main()
    except BeccaError as e:
        print(f"becca: error: {e}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    main()

"""A command line naming a renamed flag is told the new name, a removed one why; nothing starts."""

from __future__ import annotations

import subprocess
import sys

import pytest

from runtime.renamed_flags import USAGE_ERROR


@pytest.mark.parametrize(
    ("command", "old", "new"),
    [
        (["-m", "launch.cli", "run", "arm3d", "--realtime"], "--realtime", "--wall-clock"),
        (["-m", "launch.cli", "run", "--no-realtime"], "--no-realtime", "--no-wall-clock"),
        (["-m", "world_procs.nodes.world", "--realtime"], "--realtime", "--wall-clock"),
        (
            ["-m", "agent_proc.node", "--run", "x", "--realtime"],
            "--realtime",
            "--skip-missed-steps",
        ),
    ],
    ids=["becca run", "becca run --no-", "world process", "agent process"],
)
def test_an_old_flag_is_named_with_its_new_name(command, old, new):
    done = subprocess.run([sys.executable, *command], capture_output=True, text=True, timeout=60)
    assert done.returncode == USAGE_ERROR, done.stderr
    assert f"{old} was renamed: it is {new} now" in done.stderr


@pytest.mark.parametrize("flag", ["--one-zenoh-thread", "--no-one-zenoh-thread"])
def test_a_removed_flag_is_told_what_is_the_default_now(flag):
    command = [sys.executable, "-m", "launch.cli", "run", "grid1d", flag]
    done = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert done.returncode == USAGE_ERROR, done.stderr
    assert f"{flag} was removed: each loop process has one Zenoh thread by default" in done.stderr


def test_the_new_flags_are_the_processes_own():
    from agent_proc.node import AgentConfig
    from launch.run import Run
    from world_procs.nodes.world import WorldConfig

    assert Run(wall_clock=True).spec().process("world").args["wall_clock"] is True
    assert WorldConfig(wall_clock=True).wall_clock
    assert AgentConfig(skip_missed_steps=True).skip_missed_steps

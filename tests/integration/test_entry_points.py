"""Every entry point starts: `--help` of each process module and of `becca`, and clear errors."""

from __future__ import annotations

import subprocess
import sys

import pytest
from becca_procs import BECCA, PROCESS_MODULES, ROOT

pytestmark = pytest.mark.timeout(120)


def _run(cmd: list[str], timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        cmd, cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.parametrize("module", [*PROCESS_MODULES.values(), "launch.bench.pingpong"])
def test_process_module_help(module):
    r = _run([sys.executable, "-m", module, "--help"])
    assert r.returncode == 0, r.stderr
    assert "--zenoh.connect" in r.stdout and "--zenoh.mode" in r.stdout
    if module != "launch.bench.pingpong":
        assert "--run" in r.stdout and "--task" in r.stdout


@pytest.mark.parametrize(
    "args", [["--help"], ["run", "--help"], ["launch", "--help"], ["tasks", "--help"]], ids=" ".join
)
def test_becca_help(args):
    r = _run([*BECCA, *args])
    assert r.returncode == 0, r.stderr
    assert "usage: becca" in r.stdout


def test_becca_help_lists_the_subcommands():
    out = _run([*BECCA, "--help"]).stdout
    for sub in ("run", "launch", "tasks"):
        assert sub in out


def test_becca_tasks_lists_the_registry():
    from world_procs.registry import HARDWARE_TASKS, names

    r = _run([*BECCA, "tasks"])
    lines = r.stdout.splitlines()
    assert r.returncode == 0 and lines[: len(names())] == names()
    hardware = [line.split()[0] for line in lines[len(names()) :]]
    assert hardware == sorted(HARDWARE_TASKS)
    assert all("(hardware" in line for line in lines[len(names()) :])


def test_unknown_task_is_a_clear_error():
    r = _run([*BECCA, "run", "nosuchtask", "--steps", "10"])
    assert r.returncode == 2
    assert "becca: error:" in r.stderr and "unknown task 'nosuchtask'" in r.stderr
    assert "Traceback" not in r.stderr


def test_bad_launch_file_is_a_clear_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[run]\nname = 'x'\n[process.world]\n")
    r = _run([*BECCA, "launch", str(path)])
    assert r.returncode == 2
    assert "becca: error:" in r.stderr and "missing ['preprocess', 'reward', 'agent']" in r.stderr
    assert "Traceback" not in r.stderr


def test_unknown_agent_is_refused_before_anything_spawns():
    r = _run([*BECCA, "run", "--agent", "nosuch", "--steps", "10", "--no-progress"])
    assert r.returncode == 2
    assert "process 'agent'" in r.stderr and "no agent 'nosuch'" in r.stderr
    assert "ready on" not in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("group", "commands"),
    [
        ("bench", ["loop", "agent", "suite", "world", "features", "record", "restart"]),
        ("log", ["info", "echo", "repair"]),
    ],
)
def test_a_command_group_lists_its_commands_and_nests_them(group, commands):
    asked = _run([*BECCA, group, "--help"])
    assert asked.returncode == 0
    assert f"usage: becca {group} [-h] {{{','.join(commands)}}}" in asked.stdout
    bare = _run([*BECCA, group])
    assert bare.returncode == 2 and "Expected one of" in bare.stdout + bare.stderr
    for command in commands:
        usage = _run([*BECCA, group, command, "--help"]).stdout
        assert usage.startswith(f"usage: becca {group} {command} "), usage[:80]
        assert f"{group}-{command}" not in usage


def test_one_flag_per_meaning():
    """--save is where the checkpoint goes; the old --checkpoint-out is gone, said clearly."""
    r = _run([*BECCA, "run", "--checkpoint-out", "x.becca", "--steps", "1"])
    assert r.returncode == 2 and "--checkpoint-out" in r.stdout + r.stderr


def test_becca_check_runs_the_conformance_checks():
    r = _run([*BECCA, "check", "grid1d", "gym:FrozenLake-v1"])
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith("grid1d: ok (")
    bad = _run([*BECCA, "check", "grid1dd"])
    assert bad.returncode == 2 and "did you mean 'grid1d'" in bad.stderr


def test_run_help_gives_the_pinning_threshold_the_launcher_uses():
    from launch.placement import MEASURE_FROM_STEPS

    out = _run([*BECCA, "run", "--help"]).stdout
    words = " ".join(out.replace("│", " ").split())
    assert f"a run of fewer than {MEASURE_FROM_STEPS:,} steps is left to the OS" in words, words

"""Gymnasium task ids: `gym:MODULE:EnvId`, gymnasium.make's arguments in the id, `--env-arg`,
launch files' `env_args`, and the errors for an unknown module, id or argument."""

from __future__ import annotations

import importlib.util
import subprocess

import pytest

pytest.importorskip("gymnasium", reason="the Gymnasium bridge needs gymnasium")

from mujoco_runs import BECCA, ROOT  # noqa: E402

from launch import cli  # noqa: E402
from launch.launchfile import LaunchError, load  # noqa: E402
from launch.run import Run  # noqa: E402
from world_procs.gym import (  # noqa: E402
    BadEnvArg,
    GymArgsRefused,
    GymEnvNotFound,
    GymId,
    GymModuleNotFound,
    parse_env_arg,
    parse_task,
    with_env_args,
)
from world_procs.registry import canonical, check, make  # noqa: E402

HAS_MINIGRID = importlib.util.find_spec("minigrid") is not None


def test_an_id_parses_into_what_gymnasium_make_is_given():
    gid = parse_task("gym:minigrid:MiniGrid-Empty-5x5-v0")
    assert gid == GymId("MiniGrid-Empty-5x5-v0", "minigrid")
    assert gid.make_id == "minigrid:MiniGrid-Empty-5x5-v0"
    gid = parse_task("gym:FrozenLake-v1( map_name = '8x8', is_slippery=False )")
    assert gid.make_kwargs() == {"map_name": "8x8", "is_slippery": False}
    assert gid.task == "gym:FrozenLake-v1(is_slippery=False,map_name='8x8')"  # sorted, no spaces
    assert parse_task(gid.task) == gid  # the canonical spelling reads back as itself
    assert parse_task("gym:ALE/Pong-v5(frameskip=(2, 5))").make_kwargs() == {"frameskip": (2, 5)}
    assert canonical('gym:FrozenLake-v1(map_name="8x8")') == "gym:FrozenLake-v1(map_name='8x8')"
    assert canonical("grid1d") == "grid1d"


def test_env_args_are_python_literals_and_a_bad_one_is_named():
    assert parse_env_arg("is_slippery=False") == ("is_slippery", False)
    assert parse_env_arg("map_name='8x8'") == ("map_name", "8x8")
    assert parse_env_arg("desc=['SF', 'HG']") == ("desc", ["SF", "HG"])
    with pytest.raises(BadEnvArg, match=r"the value of map_name, '8x8', is not a Python literal"):
        parse_env_arg("map_name=8x8")
    with pytest.raises(BadEnvArg, match="expected KEY=VALUE"):
        parse_env_arg("is_slippery")
    with pytest.raises(BadEnvArg, match="not a Python literal"):
        parse_env_arg("x=__import__('os').getcwd()")  # read, never run
    with pytest.raises(BadEnvArg, match="the value of map_name, '8x8'"):
        parse_task("gym:FrozenLake-v1(map_name=8x8)")
    with pytest.raises(BadEnvArg, match="keyword arguments only"):
        parse_task("gym:FrozenLake-v1('8x8')")
    with pytest.raises(BadEnvArg, match="given twice"):
        parse_task("gym:FrozenLake-v1(a=1, a=2)")
    with pytest.raises(BadEnvArg, match="already given in task"):
        with_env_args("gym:FrozenLake-v1(map_name='4x4')", ["map_name='8x8'"], "--env-arg")
    with pytest.raises(BadEnvArg, match="for gym: tasks"):
        with_env_args("grid1d", ["a=1"], "--env-arg")


def test_an_unknown_module_is_named_with_the_closest():
    with pytest.raises(GymModuleNotFound, match=r"no module 'minigird'.*did you mean 'minigrid'"):
        check("gym:minigird:MiniGrid-Empty-5x5-v0")


def test_a_refused_keyword_passes_gymnasium_s_own_error_through():
    with pytest.raises(GymArgsRefused, match="unexpected keyword argument 'bogus'"):
        make("gym:FrozenLake-v1(bogus=1)").world  # noqa: B018
    with pytest.raises(LaunchError, match="unexpected keyword argument 'bogus'"):
        Run(task="gym:FrozenLake-v1", env_arg=("bogus=1",), agent="random").spec()


def test_gymnasium_make_s_arguments_reach_the_environment():
    task = make("gym:FrozenLake-v1(map_name='8x8',is_slippery=False)")
    assert task.name == "gym:FrozenLake-v1(is_slippery=False,map_name='8x8')"
    assert task.interface().n_sensors == 64 + 1  # 8 x 8 cells, then episode_start
    assert task.world.env.unwrapped.desc.shape == (8, 8)
    assert task.interface().family == "gym:FrozenLake-v1"
    task.close()


@pytest.mark.skipif(not HAS_MINIGRID, reason="needs the minigrid extra")
def test_an_unknown_id_within_a_known_module_suggests_the_module_s_closest():
    with pytest.raises(
        GymEnvNotFound,
        match=r"'MiniGrid-Empty-5x5-v9' in module 'minigrid'.*did you mean "
        r"gym:minigrid:MiniGrid-Empty-5x5-v0\? \(module 'minigrid' registers \d+ ids\)",
    ):
        check("gym:minigrid:MiniGrid-Empty-5x5-v9")
    # Gymnasium alone does not know it (in a fresh process: this one has imported minigrid)
    r = subprocess.run(
        [*BECCA, "check", "gym:MiniGrid-Empty-5x5-v0"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == 2, r.stderr
    assert "registers it when imported: gym:minigrid:MiniGrid-Empty-5x5-v0" in r.stderr


def test_run_and_launch_files_put_env_args_in_the_task_id(tmp_path):
    spec = Run(
        task="gym:FrozenLake-v1", env_arg=("map_name='8x8'", "is_slippery=False"), agent="random"
    ).spec()
    assert spec.task == "gym:FrozenLake-v1(is_slippery=False,map_name='8x8')"
    assert spec.run.startswith("gym-FrozenLake-v1-is_slippery-False-map_name-8x8-")
    file = tmp_path / "run.toml"
    file.write_text(
        '[run]\ntask = "gym:FrozenLake-v1"\nenv_args = { map_name = "8x8" }\n'
        "[process.world]\nenv_args = { is_slippery = false }\n"
        '[process.preprocess]\n[process.reward]\n[process.agent]\nagent = "random"\n'
    )
    launched = load(file)
    assert launched.task == spec.task
    assert "env_args" not in launched.process("world").args  # not a flag of the world process
    file.write_text(file.read_text().replace("is_slippery = false", 'map_name = "4x4"'))
    with pytest.raises(LaunchError, match="map_name given in both env_args tables"):
        load(file)


def test_the_command_line_names_a_bad_env_arg(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["run", "gym:FrozenLake-v1", "--env-arg", "map_name=8x8", "--no-progress"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--env-arg 'map_name=8x8': the value of map_name, '8x8', is not a Python literal" in err
    assert "--env-arg \"map_name='8x8'\"" in err  # the spelling that survives the shell

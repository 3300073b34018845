"""mavlink3d is quad3d's twin: the same interface, listed apart, and clear without a vehicle."""

from __future__ import annotations

import pytest

from world_procs.registry import HARDWARE_TASKS, VEHICLE_WORLD_MODULE, make, names

pytest.importorskip("mujoco", reason="quad3d needs MuJoCo")


def test_mavlink3d_declares_quad3d_s_interface():
    sim, hardware = make("quad3d").interface(), make("mavlink3d").interface()
    assert hardware == sim


def test_hardware_tasks_are_made_but_not_listed_with_the_sim_tasks():
    assert "mavlink3d" in HARDWARE_TASKS and "mavlink3d" not in names()
    assert make("mavlink3d").name == "mavlink3d"


def test_a_hardware_run_uses_the_vehicle_world_process():
    from launch.launchfile import default_spec

    spec = default_spec("mavlink3d", world_args={"vehicle": "tcp:127.0.0.1:5760"})
    assert spec.process("world").module == VEHICLE_WORLD_MODULE
    assert spec.process("world").argv() == ["--vehicle", "tcp:127.0.0.1:5760"]
    assert spec.process("agent").args["skip_missed_steps"] is True
    assert default_spec("quad3d").process("world").module == "world_procs.nodes.world"


def test_without_a_vehicle_the_world_says_what_to_pass():
    with pytest.raises(ValueError, match="--vehicle"):
        make("mavlink3d").world.reset()


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["run", "mavlink3d", "--steps", "5"], "give its address with --vehicle"),
        (["run", "grid1d", "--vehicle", "tcp:127.0.0.1:5760"], "are for hardware tasks"),
    ],
)
def test_vehicle_flags_only_with_hardware_tasks(argv, says, capsys):
    from launch.cli import main

    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert says in capsys.readouterr().err


def test_a_launch_file_for_a_hardware_task(tmp_path):
    from launch.launchfile import load

    toml = tmp_path / "drone.toml"
    toml.write_text(
        '[run]\ntask = "mavlink3d"\n[process.world]\nvehicle = "udpin:0.0.0.0:14550"\n'
        "period = 1.5\n[process.preprocess]\n[process.reward]\n[process.agent]\n"
    )
    spec = load(toml).validate()
    assert spec.process("world").module == VEHICLE_WORLD_MODULE
    assert spec.process("world").argv() == ["--vehicle", "udpin:0.0.0.0:14550", "--period", "1.5"]
    assert spec.process("agent").args["skip_missed_steps"] is True

"""mavlink3d as processes against the vehicle simulator: the world's safe states, a whole run,
and the transfer of a quad3d-trained agent by file and over the bus (and a refused mismatch)."""

from __future__ import annotations

import json
import secrets
import signal
import sys
import time
from pathlib import Path

import pytest
from sim_procs import Proc, checkpoint_server

from agent_proc.agent import Agent
from world_procs.registry import make

pytestmark = pytest.mark.slow

FAST = ("--kp", "10", "--max-speed", "10", "--max-accel", "80", "--land-speed", "3")
"""Dynamics quick enough to fly one cell within a 0.2 s period."""
SIM_ARGS = ("--estimator-delay-s", "0.2", "--arm-delay-s", "0", *FAST)
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]


def world_process(address: str, run: str, *args: str) -> Proc:
    return Proc(
        [sys.executable, "-m", "world_procs.nodes.vehicle_world", "--run", run, "--vehicle", address,
         "--period", "0.2", "--max-speed", "10", *args]
    )  # fmt: skip


def test_a_restarted_world_takes_over_a_flying_vehicle(vehicle_sim):
    sim = vehicle_sim("tcp", *SIM_ARGS)
    first = world_process(sim.address, f"t-{secrets.token_hex(3)}")
    first.wait_for("ready on")
    first.proc.kill()  # no landing: the vehicle is left flying
    first.finish(10)
    second = world_process(sim.address, f"t-{secrets.token_hex(3)}")
    second.wait_for("already airborne")
    second.wait_for("ready on")
    assert "taking off" not in second.log()
    second.proc.send_signal(signal.SIGTERM)  # in flight: land and disarm, then exit
    assert second.finish(60) == 0, second.log()
    assert "landed and disarmed" in second.log()
    sim.wait_for("mode LAND")
    sim.wait_for("disarmed")


def test_sigterm_during_startup_gives_up_at_once(vehicle_sim):
    sim = vehicle_sim("tcp", "--estimator-delay-s", "60")  # its estimator never gets ready
    world = world_process(sim.address, f"t-{secrets.token_hex(3)}")
    world.wait_for("asking for telemetry")
    t0 = time.monotonic()
    world.proc.send_signal(signal.SIGTERM)
    assert world.finish(60) == 0, world.log()
    assert time.monotonic() - t0 < 15.0, "it waited for the estimator timeout (120 s)"
    assert "stopped during start-up" in world.log()
    assert "armed in" not in sim.log()


def test_world_whose_agent_vanishes_holds_then_lands(vehicle_sim):
    sim = vehicle_sim("udp", *SIM_ARGS)
    run = f"t-{secrets.token_hex(3)}"
    world = world_process(sim.address, run, "--agent-timeout-s", "30", "--land-after-s", "1")
    module = "world_procs.nodes.preprocess"  # the agent learns the run's interface there
    preprocess = Proc([sys.executable, "-m", module, "--task", "mavlink3d", "--run", run])
    agent = Proc([sys.executable, "-m", "agent_proc.node", "--run", run])
    try:
        world.wait_for("agent present")
        agent.proc.kill()  # no goodbye: its liveliness token times out
        agent.finish(5)
        world.wait_for("token gone")
        assert "agent gone" in world.wait_for("failsafe HOLD")
        world.wait_for("failsafe LAND")
        sim.wait_for("disarmed after landing")
    finally:
        world.proc.send_signal(signal.SIGTERM)
        preprocess.proc.send_signal(signal.SIGTERM)
        assert world.finish(60) == 0, world.log()
        assert preprocess.finish(20) == 0, preprocess.log()


def becca_run(*args: str) -> tuple[dict, str]:
    p = Proc([*BECCA, "run", *args, "--json", "--no-progress"])
    code = p.finish(120)
    assert code == 0, p.log()
    return json.loads(p.lines[-1]), p.log()


@pytest.fixture(scope="module")
def sim_checkpoint(tmp_path_factory) -> Path:
    """A BECCA agent trained on quad3d in lockstep."""
    out = tmp_path_factory.mktemp("transfer") / "sim.ckpt"
    summary, _ = becca_run("quad3d", "--steps", "100", "--save", str(out), "--quiet")
    assert summary["steps"] == 100 and out.is_file()
    return out


def test_quad3d_checkpoint_flies_mavlink3d_by_file(vehicle_sim, sim_checkpoint):
    sim = vehicle_sim("tcp", *SIM_ARGS)
    summary, log = becca_run(
        "mavlink3d", "--vehicle", sim.address, "--period", "0.2", "--steps", "15",
        "--checkpoint", str(sim_checkpoint),
    )  # fmt: skip
    assert summary["task"] == "mavlink3d" and summary["steps"] == 15
    assert summary["rewards_received"] == 15
    assert f"resumed from {sim_checkpoint} at agent step 100" in log
    assert "landed and disarmed" in log
    done = next(line for line in log.splitlines() if "done after 15 steps" in line)
    assert "'failsafe': 'normal'" in done


def test_quad3d_checkpoint_pulled_over_the_bus(sim_checkpoint):
    """The sim side's agent listens on its machine's endpoint; the hardware-side agent connects
    to it, pulls the checkpoint from its queryable, verifies it and starts from it."""
    # the sim run is over: its agent, started from the file, serves the checkpoint alone
    server, key, endpoint = checkpoint_server(sim_checkpoint)
    hw_run = f"hw-{secrets.token_hex(3)}"
    bus = ["--run", hw_run, "--zenoh.connect", endpoint, "--zenoh.multicast", "False"]
    preprocess = Proc(
        [sys.executable, "-m", "world_procs.nodes.preprocess", "--task", "mavlink3d", *bus]
    )  # the hardware run's interface
    try:
        server.wait_for(f"serving the checkpoint on {key}")
        hardware = Proc(
            [
                sys.executable,
                "-m",
                "agent_proc.node",
                "--skip-missed-steps",
                "--checkpoint-from",
                key,
                *bus,
            ]
        )
        hardware.wait_for("ready on")
        hardware.proc.send_signal(signal.SIGINT)
        assert hardware.finish(10) == 0, hardware.log()
        assert f"pulled checkpoint from {key}" in hardware.log()
        assert f"resumed from {key} at agent step 100" in hardware.log()
        server.wait_for("agent INFO served checkpoint")
    finally:
        server.proc.send_signal(signal.SIGINT)
        server.finish(10)
        preprocess.proc.send_signal(signal.SIGINT)
        preprocess.finish(10)


def test_no_checkpoint_on_the_key_is_a_clear_error():
    p = Proc(
        [sys.executable, "-m", "agent_proc.node", "--checkpoint-from",
         f"becca/nobody-{secrets.token_hex(3)}/agent/checkpoint", "--checkpoint-timeout-s", "1"]
    )  # fmt: skip
    assert p.finish(30) != 0
    assert "no agent served a checkpoint" in p.log()


def test_a_checkpoint_of_another_interface_is_refused(tmp_path):
    iface = make("grid1d").interface()
    wrong = tmp_path / "grid1d.ckpt"
    Agent(
        iface.n_sensors,
        iface.n_actions,
        sensor_names=iface.sensor_names,
        action_names=iface.action_names,
        family=iface.family,
    ).save(wrong)
    run = ["--run", f"wrong-{secrets.token_hex(3)}"]
    preprocess = Proc(
        [sys.executable, "-m", "world_procs.nodes.preprocess", "--task", "mavlink3d", *run]
    )  # the run's interface, which the agent checks the checkpoint against
    p = Proc([sys.executable, "-m", "agent_proc.node", "--checkpoint", str(wrong), *run])
    try:
        assert p.finish(30) == 2
    finally:
        preprocess.proc.send_signal(signal.SIGINT)
        preprocess.finish(10)
    refusal = p.wait_for("cannot start from the checkpoint")
    assert "n_sensors: checkpoint has" in refusal and "n_actions" in refusal
    assert "family" in refusal

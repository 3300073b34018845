"""mavlink3d runs on real autopilots (ArduCopter and PX4 SITL) as a user starts them.

A BECCA agent trained on quad3d in lockstep flies each autopilot, started from the file
(`--checkpoint`) and, on ArduCopter, pulled over the bus from the sim side's agent
(`--checkpoint-from`); a fresh agent flies a fresh vehicle for comparison, and every run ends
landed and disarmed. The sim-trained agent must beat the fresh one on ArduCopter; on PX4,
whose vehicle lags its commanded cell, the scores are only printed (pytest -s). The world
process lands on SIGTERM and SIGINT in flight, and PX4 holds, then lands, when its agent
falls silent.
"""

from __future__ import annotations

import json
import secrets
import signal
import sys
import time
from pathlib import Path

import pytest
from sim_procs import Proc, checkpoint_server
from sitl_procs import Observer, config, wait_disarmed, wait_mode

from mavlink.failsafe import FailsafeState
from mavlink.mav import mavlink
from mavlink.vehicle import Vehicle

pytestmark = pytest.mark.slow

BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]
SIM_STEPS = 3000
"""Lockstep quad3d steps of the sim-trained agent (it scores 1.0 on quad3d by then)."""
SIM_SEED = "34"
"""A quad3d seed whose quad starts in cell (0, 0, 0), where the vehicle starts: an agent
trained from seed 0's start, (2, 1, 1), next to the rewarded cell, never learns the way from
(0, 0, 0) and scores no better than a fresh agent on the vehicle."""
ARDUCOPTER_STEPS, ARDUCOPTER_PERIOD = "30", "0.5"
"""A run on ArduCopter (10x): 30 steps of 0.5 s, time to fly a cell each."""
PX4_STEPS, PX4_PERIOD = "20", "1"
"""A run on PX4 (real time only): 20 steps of 1 s."""
SLACK_S = 1.5
"""Allowance on a loaded machine for a failsafe's time on top of its setting."""
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
TAKEOFF_M = 1.0
"""The grid's lowest layer."""
RUN_TIMEOUT_S = 150.0


def becca_run(*args: str) -> tuple[dict, str]:
    """`becca run ... --json`: its summary and its log; fails the test unless it exits 0."""
    p = Proc([*BECCA, "run", *args, "--json", "--no-progress"])
    code = p.finish(RUN_TIMEOUT_S)
    assert code == 0, p.log()
    return json.loads(p.lines[-1]), p.log()


def landed(log: str) -> bool:
    """The run's world landed and disarmed the vehicle by itself, before any kill."""
    return (
        "landed and disarmed" in log
        and "landing did not finish" not in log
        and "did not stop within" not in log
    )


def show(autopilot: str, agent: str, summary: dict) -> None:
    print(
        f"{autopilot}: {agent}: score {summary['score']:+.3f}, mean reward"
        f" {summary['mean_reward']:+.3f} over {summary['steps']} steps"
    )


@pytest.fixture(scope="module")
def sim_checkpoint(tmp_path_factory) -> Path:
    """A BECCA agent trained on quad3d in lockstep."""
    out = tmp_path_factory.mktemp("transfer") / "sim.ckpt"
    summary, _ = becca_run(
        "quad3d", "--steps", str(SIM_STEPS), "--seed", SIM_SEED, "--save", str(out), "--quiet"
    )
    assert summary["steps"] == SIM_STEPS and out.is_file()
    print(f"quad3d (lockstep sim): score {summary['score']:+.3f} after {SIM_STEPS} steps")
    return out


def hardware_config(tmp_path: Path, endpoint: str) -> Path:
    """A Zenoh config that joins the sim side's agent at `endpoint` (no multicast)."""
    path = tmp_path / "hardware.json5"
    path.write_text(
        json.dumps(
            {
                "mode": "peer",
                "listen": {"endpoints": ["tcp/127.0.0.1:0"]},
                "connect": {"endpoints": [endpoint]},
                "scouting": {"multicast": {"enabled": False}},
            }
        )
    )
    return path


def test_sim_trained_agent_flies_arducopter_by_file_and_over_the_bus(
    arducopter, sim_checkpoint, tmp_path
):
    def run(*args: str) -> tuple[dict, str]:  # each on a fresh autopilot: the same start
        sitl = arducopter()
        return becca_run("mavlink3d", "--vehicle", sitl.serial0, "--steps", ARDUCOPTER_STEPS,
                         "--period", ARDUCOPTER_PERIOD, *args)  # fmt: skip

    by_file, log = run("--checkpoint", str(sim_checkpoint))
    assert f"resumed from {sim_checkpoint}" in log and landed(log), log
    show("ArduCopter", "sim-trained (file)", by_file)

    # the sim run is over: its agent, started from the file, serves the checkpoint alone
    server, key, endpoint = checkpoint_server(sim_checkpoint)
    try:
        server.wait_for(f"serving the checkpoint on {key}")
        config = hardware_config(tmp_path, endpoint)
        by_bus, log = run("--checkpoint-from", key, "--zenoh-config", str(config))
    finally:
        server.proc.send_signal(signal.SIGINT)
        server.finish(10)
    assert f"pulled checkpoint from {key}" in log and landed(log), log
    show("ArduCopter", "sim-trained (bus)", by_bus)

    fresh, log = run()
    assert landed(log), log
    show("ArduCopter", "fresh", fresh)
    for summary in (by_file, by_bus, fresh):
        assert summary["rewards_received"] == int(ARDUCOPTER_STEPS)
    assert by_file["mean_reward"] > fresh["mean_reward"]
    assert by_bus["mean_reward"] > fresh["mean_reward"]


def world_process(address: str, *args: str) -> Proc:
    """mavlink3d's world process alone: it starts the vehicle, then waits for a run."""
    return Proc(
        [sys.executable, "-m", "world_procs.nodes.vehicle_world", "--run",
         f"t-{secrets.token_hex(3)}", "--vehicle", address, *args]
    )  # fmt: skip


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_in_flight_lands_and_disarms_arducopter(arducopter, sig):
    sitl = arducopter()
    world = world_process(sitl.serial0)
    world.wait_for("ready on")
    obs = Observer(sitl.serial1, {})
    try:
        obs.wait(
            lambda: bool(
                obs.seen["HEARTBEAT"][-1].msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            ),
            "armed",
        )
        world.proc.send_signal(sig)
        assert world.finish(60) == 0, world.log()
        assert landed(world.log()), world.log()
        beat = obs.seen["HEARTBEAT"][-1].msg
        assert not beat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and obs.mode() == "LAND"
    finally:
        obs.close()


def test_sim_trained_agent_flies_px4_and_px4_lands_when_its_agent_falls_silent(px4, sim_checkpoint):
    def run(*args: str) -> tuple[dict, str]:  # each on a fresh autopilot: the same start
        sitl = px4()
        try:
            return becca_run("mavlink3d", "--vehicle", sitl.address, "--steps", PX4_STEPS,
                             "--period", PX4_PERIOD, *args)  # fmt: skip
        finally:  # PX4 runs in real time: one left running on the ground slows the next
            sitl.stop()

    by_file, log = run("--checkpoint", str(sim_checkpoint))
    assert f"resumed from {sim_checkpoint}" in log and landed(log), log
    assert "not streamed" not in log, "an interval PX4 does not stream was asked for"
    show("PX4", "sim-trained (file)", by_file)
    fresh, log = run()
    assert landed(log), log
    show("PX4", "fresh", fresh)
    # not compared: PX4 often ends a step short of its commanded cell (about a third of the
    # moves at 1 to 1.5 s a step), and the sim-trained agent then wins some runs, not all

    # the agent goes silent: hold after agent_timeout_s, land land_after_s later. PX4 reports
    # its own smoothed trajectory as its target, so the hold is the link's; LAND is PX4's word
    # on an autopilot of its own, alone: beside two others that had landed, one once failed to
    # reach its first target within the start-up's 30 s
    vehicle = Vehicle(config(px4().address, link_timeout_s=3.0))  # PX4 beats at 1 Hz
    obs = Observer.on(vehicle.link.conn)
    with vehicle:
        t0 = time.monotonic()
        vehicle.start(TAKEOFF_M)
        armed = obs.first("HEARTBEAT", lambda m: bool(m.base_mode & ARMED), t0)
        print(f"PX4 SITL: start-up to armed: {armed - t0:.2f} s; to hovering over the first"
              f" cell: {time.monotonic() - t0:.2f} s")  # fmt: skip
        vehicle.expect_agent()
        silent = time.monotonic()
        held = obs.wait(lambda: vehicle.failsafe.state is FailsafeState.HOLD, "a hold", 30)
        land_at = wait_mode(obs, "LAND", silent)
        to_hold, to_land = held - silent, land_at - held
        print(f"PX4 SITL: agent silence to hold: {to_hold:.2f} s; hold to LAND: {to_land:.2f} s")
        assert vehicle.cfg.agent_timeout_s - 0.2 < to_hold < vehicle.cfg.agent_timeout_s + SLACK_S
        # PX4's heartbeat comes at 1 Hz: its LAND shows up to a second after it was set
        assert vehicle.cfg.land_after_s - 0.2 < to_land < vehicle.cfg.land_after_s + SLACK_S + 1
        wait_disarmed(obs)

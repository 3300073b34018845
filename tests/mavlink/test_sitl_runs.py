"""mavlink3d runs on real autopilots (ArduCopter and PX4 SITL) as a user starts them.

Transfer from any start: a BECCA agent trained on quad3d in lockstep (`becca run quad3d
--save`) with each of `SEEDS`, whose quads start in different cells and are relocated now and
then, flies each autopilot from the vehicle's own start, by file (`--checkpoint`) and, once,
pulled over the bus from the sim side's agent (`--checkpoint-from`); a fresh agent of the same
seed flies a fresh vehicle for comparison. Every flight starts its own autopilot (so it takes
off into cell (0, 0, 0)) and ends landed and disarmed, and the sim-trained agent must beat the
fresh one on every seed on both autopilots (a flight whose autopilot failed its own start-up,
its simulated sensors lapsing under load, is flown once more on a fresh one). The flights run
`LANES` at a time while the agents train. The world process lands on SIGTERM and SIGINT in flight, and PX4 holds, then lands,
when its agent falls silent.
"""

from __future__ import annotations

import json
import secrets
import signal
import sys
import time
from concurrent.futures import FIRST_EXCEPTION, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import pytest
from sim_procs import Proc, checkpoint_server
from sitl_procs import Observer, SitlProcess, config, wait_disarmed, wait_mode

from mavlink.failsafe import FailsafeState
from mavlink.mav import mavlink
from mavlink.vehicle import Vehicle

pytestmark = pytest.mark.slow

BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]
SEEDS = range(5)
"""quad3d seeds the transfer must hold for: their quads start in different cells."""
SIM_STEPS = 3000
"""Lockstep quad3d steps of each sim-trained agent."""
FLIGHT_STEPS = 30
"""Steps of every flight, trained or fresh."""
PERIODS = {"ArduCopter": "0.5", "PX4": "1"}
"""Seconds per step: ArduCopter (10x) flies a cell in 0.5 s; PX4 (real time only) ends a sixth
to a fifth of its steps short of the commanded cell at 1 s, and more below."""
BUS_SEED = 0
"""The seed whose ArduCopter flight pulls its checkpoint over the bus instead of the file."""
LANES = 4
"""Flights at once, each on its own autopilot. One after another, the 20 flights would take
about 15 minutes (PX4's a minute each alone, start-up and landing included; ArduCopter's half
that); side by side each is slower (PX4 70-90 s, ArduCopter 30-45 s), and the whole test took
391 s three at a time, 312 s four at a time, on this 2-core machine at a load of 4 to 9 (after
the merge of the agent's arbiter, 362 s, 386 s and 320 s four at a time at a load of 3 to 13). The
last trained agent is ready about 200 s in, so more lanes would mostly wait."""
SLACK_S = 1.5
"""Allowance on a loaded machine for a failsafe's time on top of its setting."""
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
TAKEOFF_M = 1.0
"""The grid's lowest layer."""
FLIGHT_ATTEMPTS = 2
"""Tries of a flight whose autopilot failed its own start-up (`starved_start`), each on a fresh
autopilot: in CI a PX4 beside three other flights and the suite once lost its simulated
barometer and compass right after arming, and its failsafe landed it before the run began. A
flight that fails any other way fails the test at once."""
RUN_TIMEOUT_S = 240.0
"""Longest `becca run`: a PX4 flight took up to 90 s with three others beside it under load."""
TRANSFER_TIMEOUT_S = 1200
"""The whole transfer test (5 to 7 minutes): generous, as the flights share 2 loaded cores."""


STARVED_TEXTS = ("No valid data from", "TIMEOUT")
"""What a starved autopilot says of its own simulated sensors (PX4: `MAG #0 failed: TIMEOUT!`,
`Preflight Fail: No valid data from Baro 0`)."""


def becca_run(*args: str) -> tuple[int, dict | None, str]:
    """`becca run ... --json`: its exit code, its summary (None unless it exited 0), its log."""
    p = Proc([*BECCA, "run", *args, "--json", "--no-progress"])
    code = p.finish(RUN_TIMEOUT_S)
    return code, json.loads(p.lines[-1]) if code == 0 else None, p.log()


def starved_start(log: str) -> bool:
    """The autopilot, not becca, failed the flight: its simulated sensors lapsed during the
    vehicle's start-up, so the run never stepped."""
    return "vehicle start-up failed" in log and any(t in log for t in STARVED_TEXTS)


def landed(log: str) -> bool:
    """The run's world landed and disarmed the vehicle by itself, before any kill."""
    return (
        "landed and disarmed" in log
        and "landing did not finish" not in log
        and "did not stop within" not in log
    )


def train(seed: int, out: Path) -> Path:
    """A BECCA agent trained on quad3d in lockstep with `seed`, saved to `out`."""
    code, summary, log = becca_run(
        "quad3d", "--steps", str(SIM_STEPS), "--seed", str(seed), "--save", str(out), "--quiet"
    )
    assert code == 0 and summary is not None, log
    assert summary["steps"] == SIM_STEPS and out.is_file()
    print(f"quad3d (lockstep sim), seed {seed}: score {summary['score']:+.3f}")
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


@dataclass(frozen=True)
class Flight:
    """One mavlink3d run on a fresh autopilot: which autopilot, seed and agent."""

    autopilot: str
    """A key of `PERIODS`."""
    seed: int
    trained: bool
    """From the sim-trained checkpoint of `seed`, else a fresh agent."""


@pytest.mark.early
@pytest.mark.timeout(TRANSFER_TIMEOUT_S)
def test_agents_trained_from_any_seed_beat_fresh_ones_on_both_autopilots(arducopter, px4, tmp_path):
    def autopilot(name: str) -> tuple[SitlProcess, str]:
        """A fresh autopilot, and the address mavlink3d flies it by."""
        if name == "ArduCopter":
            sitl = arducopter()
            return sitl, sitl.serial0
        sitl = px4()
        return sitl, sitl.address

    def fly(flight: Flight, checkpoint: Future[Path] | None) -> tuple[dict, str]:
        args = ["--seed", str(flight.seed)]
        server = None
        if checkpoint is not None and flight.autopilot == "ArduCopter" and flight.seed == BUS_SEED:
            # the sim run is over: its agent, started from the file, serves the checkpoint alone
            server, key, endpoint = checkpoint_server(checkpoint.result())
            server.wait_for(f"serving the checkpoint on {key}")
            config = hardware_config(tmp_path, endpoint)
            args += ["--checkpoint-from", key, "--zenoh-config", str(config)]
        elif checkpoint is not None:
            args += ["--checkpoint", str(checkpoint.result())]
        try:
            for attempt in range(1, FLIGHT_ATTEMPTS + 1):
                sitl, address = autopilot(flight.autopilot)
                try:
                    code, summary, log = becca_run(
                        "mavlink3d", "--vehicle", address, "--steps", str(FLIGHT_STEPS),
                        "--period", PERIODS[flight.autopilot], *args,
                    )  # fmt: skip
                finally:  # a SITL left running (PX4 in real time) slows the flights beside it
                    sitl.stop()
                if code == 0 or attempt == FLIGHT_ATTEMPTS or not starved_start(log):
                    break
                print(f"{flight}: the autopilot's sensors lapsed at start-up, flying it again "
                      "on a fresh autopilot")  # fmt: skip
        finally:
            if server is not None:
                server.proc.send_signal(signal.SIGINT)
                server.finish(10)
        assert code == 0 and summary is not None, log
        assert landed(log), log
        assert summary["rewards_received"] == FLIGHT_STEPS, summary
        assert "not streamed" not in log, "an interval the autopilot does not stream was asked for"
        if server is not None:
            assert f"pulled checkpoint from {key}" in log, log
        elif checkpoint is not None:
            assert f"resumed from {checkpoint.result()}" in log, log
        return summary, log

    t0 = time.monotonic()
    with ThreadPoolExecutor(1) as trainer, ThreadPoolExecutor(LANES) as lanes:
        checkpoints = {s: trainer.submit(train, s, tmp_path / f"sim{s}.ckpt") for s in SEEDS}
        # fresh agents first, while the trained ones train; PX4's longer flights first
        flights = [
            Flight(autopilot, seed, trained)
            for trained in (False, True)
            for autopilot in ("PX4", "ArduCopter")
            for seed in SEEDS
        ]
        runs = {
            f: lanes.submit(fly, f, checkpoints[f.seed] if f.trained else None) for f in flights
        }
        wait([*checkpoints.values(), *runs.values()], return_when=FIRST_EXCEPTION)
        for job in [*checkpoints.values(), *runs.values()]:  # the first failure ends the test
            if job.done() and job.exception() is not None:
                lanes.shutdown(cancel_futures=True)
                raise job.exception()
        results = {f: run.result()[0]["mean_reward"] for f, run in runs.items()}
    table = "\n".join(
        f"{autopilot}, seed {seed}: sim-trained {results[Flight(autopilot, seed, True)]:+.3f}, "
        f"fresh {results[Flight(autopilot, seed, False)]:+.3f}"
        for autopilot in PERIODS
        for seed in SEEDS
    )
    print(f"mean reward over {FLIGHT_STEPS} steps:\n{table}\n"
          f"{len(flights)} flights in {time.monotonic() - t0:.0f} s")  # fmt: skip
    beaten = [
        (a, s)
        for a in PERIODS
        for s in SEEDS
        if not results[Flight(a, s, True)] > results[Flight(a, s, False)]
    ]
    assert not beaten, f"the sim-trained agent did not beat the fresh one on {beaten}:\n{table}"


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


def test_px4_holds_then_lands_when_its_agent_falls_silent(px4):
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

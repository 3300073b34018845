"""The MAVLink link flies real ArduCopter SITL: start-up, setpoints, geofence and every failsafe.

Everything is judged on what the autopilot itself reports on a second link (SERIAL1): its
heartbeat (mode, armed), its position, and the position target it is following
(POSITION_TARGET_LOCAL_NED), which changes once per setpoint the link streams while the
setpoint walks. Times are wall-clock at `ARDUCOPTER_SPEEDUP`; they are printed (run with -s),
and asserted only as loosely as a loaded 2-core machine allows.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest
from link_cutter import LinkCutter
from sitl_procs import (
    Observer,
    config,
    hold_and_land,
    position,
    target_changes,
    target_of,
    wait_at,
    wait_disarmed,
    wait_mode,
)

from mavlink.autopilot import retryable
from mavlink.frames import ned_to_enu
from mavlink.link import CommandFailed, MavLink
from mavlink.mav import mavlink
from mavlink.vehicle import Vehicle

pytestmark = pytest.mark.slow

TAKEOFF_M = 1.0
"""The grid's lowest layer."""
RATES_HZ = {
    mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 50.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
}
"""What the second link asks for (simulated Hz: ten times as many per wall second)."""
SLACK_S = 1.5
"""Allowance on a loaded machine for a failsafe's time on top of its setting."""
FENCE_SLACK_M = 0.3
"""How far past the geofence a position may overshoot (the autopilot's own tracking error)."""
LAND_MODE = "LAND"
"""ArduCopter's mode for the link's failsafe landing and for FS_GCS_ENABLE 5."""
EARLY_ARMS = 3
"""Arming tries before the estimator is ready: each refusal must be one the link retries."""
EARLY_ARM_GAP_S = 0.5
"""Pause between them, so they meet the autopilot at different stages of its boot."""


def report(what: str, seconds: float) -> None:
    """Prints one measured time (pytest -s shows them)."""
    print(f"ArduCopter SITL: {what}: {seconds:.3f} s")


def fly(address: str, serial1: str, **overrides: float) -> tuple[Vehicle, Observer, float]:
    """A vehicle through the link, started and hovering at the lowest layer; the second link;
    and the time the link was started."""
    vehicle = Vehicle(config(address, **overrides))
    t0 = time.monotonic()
    vehicle.link.wait_heartbeat(30)  # SERIAL1 opens once SERIAL0 has its client
    obs = Observer(serial1, RATES_HZ)
    vehicle.start(TAKEOFF_M)
    return vehicle, obs, t0


def test_start_up_setpoints_fence_and_agent_silence(arducopter, caplog):
    caplog.set_level(logging.INFO, logger="mavlink")
    sitl = arducopter()
    link = MavLink(sitl.serial0)  # before the link: arm at once, as an impatient user would
    link.wait_heartbeat(30)
    refusals = []
    for _ in range(EARLY_ARMS):
        with pytest.raises(CommandFailed) as refused:
            link.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        refusals += refused.value.texts
        time.sleep(EARLY_ARM_GAP_S)
    link.close()
    print(f"ArduCopter refused early arms with: {refusals}")
    # what else it says meanwhile ("Barometer 1 calibration complete") is news, not a refusal
    refusals = [t for t in refusals if t.lower().startswith(("arm:", "prearm:"))]
    assert refusals and all(retryable(t) for t in refusals), refusals

    vehicle, obs, t0 = fly(sitl.serial0, sitl.serial1, max_speed=1.0, agent_timeout_s=2.0)
    with vehicle:
        armed = obs.first(
            "HEARTBEAT", lambda m: bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        )
        report("start-up to armed", armed - t0)
        report("start-up to hovering at the lowest layer", time.monotonic() - t0)
        assert "estimator ready" in caplog.text
        assert obs.mode() == "GUIDED"
        assert abs(position(obs)[2] - TAKEOFF_M) < 0.25

        # moves between cells, at the stream's rate: a 1 m move walks at 1 m/s, 10 setpoints
        here = position(obs)
        for step in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0, 0, 1.0])):
            cell = np.round(here) + step
            sent = time.monotonic()
            vehicle.go_to(cell)
            wait_at(obs, cell, f"the cell {cell}")
            changes = target_changes(obs, sent)
            report("command to setpoint", changes[0] - sent)
            rate = (len(changes) - 1) / (changes[-1] - changes[0])
            print(f"ArduCopter SITL: setpoint stream seen at {rate:.1f} Hz")
            assert 0.5 * vehicle.cfg.setpoint_hz < rate < 1.5 * vehicle.cfg.setpoint_hz
            assert changes[0] - sent < 1.0
            here = cell

        # a target far outside the fence: clamped, and the vehicle stays inside the box
        fence = vehicle.fence
        flown = vehicle.go_to(np.array([10.0, -10.0, 10.0]))
        assert flown is not None and not fence.clamp(flown)[1] and vehicle.clamped == 1
        outside = time.monotonic()
        wait_at(obs, flown, "the clamped corner")
        positions = [r.msg for r in obs.seen["LOCAL_POSITION_NED"] if r.at > outside]
        low, high = np.array(fence.low) - FENCE_SLACK_M, np.array(fence.high) + FENCE_SLACK_M
        assert all(
            np.all((low <= (p := ned_to_enu(np.array([m.x, m.y, m.z])))) & (p <= high))
            for m in positions
        ), "the vehicle left the geofence"
        obs.wait(
            lambda: np.allclose(target_of(obs.seen["POSITION_TARGET_LOCAL_NED"][-1].msg), flown),
            "the clamped corner as its target",
            10,
        )

        # the agent goes silent mid-move: hold within agent_timeout_s, land land_after_s later
        vehicle.expect_agent()
        vehicle.go_to(np.array([-0.5, 2.5, 1.0]))  # 3.6 m away: still walking at the timeout
        silent = vehicle.last_target_at  # not the return of go_to: a loaded machine delays it
        to_hold, to_land = hold_and_land(obs, silent, vehicle)
        report("agent silence to hold", to_hold)
        report("hold to land", to_land)
        assert vehicle.cfg.agent_timeout_s - 0.2 < to_hold < vehicle.cfg.agent_timeout_s + SLACK_S
        assert vehicle.cfg.land_after_s - 0.2 < to_land < vehicle.cfg.land_after_s + SLACK_S
        assert np.linalg.norm(position(obs)[:2] - np.array([-0.5, 2.5])) > 0.5, "it never held"
        wait_disarmed(obs)
    obs.close()


def test_agent_gone_link_cut_and_the_autopilots_gcs_failsafe(arducopter, caplog):
    caplog.set_level(logging.INFO, logger="mavlink")
    sitl = arducopter()
    host, port = sitl.serial0.removeprefix("tcp:").rsplit(":", 1)
    cutter = LinkCutter(host, int(port))

    # the agent's liveliness token goes: hold at once, land land_after_s later
    vehicle, obs, _ = fly(cutter.address, sitl.serial1, max_speed=1.0)
    vehicle.expect_agent()
    vehicle.go_to(np.array([2.0, 2.0, 1.0]))
    time.sleep(0.3)
    gone = time.monotonic()
    vehicle.agent_lost(True)
    to_hold, to_land = hold_and_land(obs, gone, vehicle)
    report("agent token gone to hold", to_hold)
    report("hold to land (token gone)", to_land)
    assert to_hold < 0.5 + SLACK_S
    assert vehicle.cfg.land_after_s - 0.2 < to_land < vehicle.cfg.land_after_s + SLACK_S
    assert "agent gone" in caplog.text
    wait_disarmed(obs)
    vehicle.close()
    obs.close()

    # the link stops hearing the vehicle (its setpoints still arrive): hold, then land
    cutter = LinkCutter(host, int(port))
    vehicle, obs, _ = fly(cutter.address, sitl.serial1, max_speed=1.0)
    vehicle.expect_agent()
    cut = time.monotonic()
    cutter.cut_downlink()
    while vehicle.failsafe.state.value != "land" and time.monotonic() < cut + 30:
        vehicle.go_to(np.array([2.0, 2.0, 1.0]))  # the agent is fine: only the link is cut
        time.sleep(0.1)
    to_hold, to_land = hold_and_land(obs, cut, vehicle)
    report("link cut to hold", to_hold)
    report("hold to land (link cut)", to_land)
    assert "vehicle link lost" in caplog.text
    assert to_hold < vehicle.cfg.link_timeout_s + SLACK_S
    assert vehicle.cfg.land_after_s - 0.2 < to_land < vehicle.cfg.land_after_s + SLACK_S
    wait_disarmed(obs)
    cutter.cut()
    vehicle.close()
    obs.close()

    # ArduPilot's own GCS failsafe: the ground station vanishes entirely, the vehicle lands
    # (FS_GCS_TIMEOUT is simulated seconds: 30 of them are 3 s of wall time at 10x)
    cutter = LinkCutter(host, int(port))
    vehicle, obs, _ = fly(cutter.address, sitl.serial1)
    obs.set_param("FS_GCS_TIMEOUT", 30)
    obs.set_param("FS_GCS_ENABLE", 5)  # 5: land
    vehicle.go_to(np.array([1.0, 1.0, 1.0]))
    wait_at(obs, np.array([1.0, 1.0, 1.0]), "the cell (1, 1, 1)")
    vanished = time.monotonic()
    cutter.cut()
    landed = wait_mode(obs, LAND_MODE, vanished)
    report("ground station gone to the autopilot's own LAND", landed - vanished)
    texts = [r.msg.text for r in obs.seen["STATUSTEXT"] if r.at > vanished]
    assert any("GCS" in t and "ailsafe" in t for t in texts), texts
    wait_disarmed(obs)
    vehicle.close()
    obs.close()

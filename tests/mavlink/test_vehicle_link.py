"""The MAVLink link against the vehicle simulator over real UDP and TCP loopback sockets.

Start-up (arming refused while the estimator settles) on ArduPilot and PX4, the setpoint rate,
the geofence, a rejected command, and the failsafe on agent silence and on link silence.
"""

from __future__ import annotations

import logging
import re
import time

import numpy as np
import pytest

from mavlink.autopilot import RetryPolicy
from mavlink.failsafe import FailsafeState
from mavlink.vehicle import StartupError, Vehicle, VehicleConfig

pytestmark = pytest.mark.slow

FAST = ("--kp", "6", "--max-speed", "8", "--max-accel", "40", "--land-speed", "3")
"""Brisk simulated dynamics, so flights in tests take fractions of a second."""
FENCE = dict(geofence_low=(-0.5, -0.5, 0.5), geofence_high=(2.5, 2.5, 2.5))


def vehicle(address: str, **overrides: object) -> Vehicle:
    cfg = VehicleConfig(address=address, **FENCE, max_speed=6.0, retry=RetryPolicy(40, 0.25))
    for k, v in overrides.items():
        setattr(cfg, k, v)
    return Vehicle(cfg, logging.getLogger("mavlink-test"))


@pytest.mark.parametrize("transport", ["tcp", "udp"])
def test_startup_refused_arming_setpoint_rate_and_geofence(vehicle_sim, transport, caplog):
    caplog.set_level(logging.INFO, "mavlink-test")
    sim = vehicle_sim(
        transport, "--estimator-delay-s", "0.5", "--arm-delay-s", "3", "--report-every-s", "1",
        *FAST,
    )  # fmt: skip
    with vehicle(sim.address) as v:
        startup_s = v.start(1.0)
        assert v.link.state.armed and v.link.state.mode == "GUIDED"
        assert abs(v.position()[2] - 1.0) < 0.2
        refusals = [r.message for r in caplog.records if "arm refused" in r.message]
        assert refusals and "Need Position Estimate" in refusals[0]
        assert "arming refused" in sim.log()
        sent0, t0 = v.setpoints_sent, time.monotonic()
        time.sleep(2.2)
        rate = (v.setpoints_sent - sent0) / (time.monotonic() - t0)
        assert rate >= 7.0, f"setpoints sent at {rate:.1f} Hz (10 Hz asked, >= 5 Hz needed)"
        last_report = [line for line in sim.lines if "setpoints:" in line][-1]  # once a second
        sim_rate = float(re.findall(r"setpoints: ([\d.]+) Hz", last_report)[0])
        print(f"{transport}: start-up {startup_s:.2f} s, setpoints {rate:.1f} Hz sent")
        goal = v.go_to([9.0, 0.0, 1.0])  # far outside the geofence
        np.testing.assert_allclose(goal, [2.5, 0.0, 1.0])
        assert v.clamped == 1
        assert v.go_to([float("nan"), 0.0, 1.0]) is None and v.rejected == 1
        time.sleep(1.5)
        assert abs(v.position()[0] - 2.5) < 0.1, "the vehicle stops at the fence"
    print(f"{transport}: setpoints {sim_rate:.1f} Hz received by the vehicle")
    assert sim_rate >= 7.0
    assert "disarmed" in sim.wait_for("disarmed")


def test_agent_silence_holds_then_lands(vehicle_sim, caplog):
    caplog.set_level(logging.INFO, "mavlink-test")
    sim = vehicle_sim("udp", "--estimator-delay-s", "0.2", "--arm-delay-s", "0", *FAST)
    with vehicle(sim.address, agent_timeout_s=0.5, land_after_s=1.0) as v:
        v.start(1.0)
        time.sleep(1.0)  # before the run starts, silence is no failsafe
        assert v.failsafe.state is FailsafeState.NORMAL
        v.expect_agent()
        v.go_to([1.0, 1.0, 1.0])
        deadline = time.monotonic() + 8
        while v.failsafe.state is not FailsafeState.LAND and time.monotonic() < deadline:
            time.sleep(0.05)
        assert v.failsafe.state is FailsafeState.LAND
        assert any("failsafe HOLD" in r.message for r in caplog.records)
        sim.wait_for("mode LAND")
        sim.wait_for("disarmed after landing")
        assert v.go_to([2.0, 2.0, 2.0]) is not None and v.failsafe.state is FailsafeState.LAND


def test_link_silence_holds_then_lands(vehicle_sim, caplog):
    caplog.set_level(logging.INFO, "mavlink-test")
    sim = vehicle_sim(
        "tcp", "--estimator-delay-s", "0.2", "--arm-delay-s", "0", "--mute-after-s", "1",
        "--mute-for-s", "3", *FAST,
    )  # fmt: skip
    with vehicle(sim.address, link_timeout_s=0.8, land_after_s=0.8) as v:
        v.start(1.0)
        deadline = time.monotonic() + 8
        while v.failsafe.state is not FailsafeState.LAND and time.monotonic() < deadline:
            v.go_to([1.0, 0.0, 1.0])  # the agent keeps talking: only the link is silent
            time.sleep(0.1)
        holds = [r.message for r in caplog.records if "failsafe HOLD" in r.message]
        assert holds and "link lost" in holds[0]
        assert any("no heartbeat for" in r.message for r in caplog.records)
        sim.wait_for("mode LAND")
        sim.wait_for("disarmed after landing")


def test_px4_startup_streams_before_offboard_and_lands(vehicle_sim, caplog):
    caplog.set_level(logging.INFO, "mavlink-test")
    sim = vehicle_sim(
        "udp", "--autopilot", "px4", "--estimator-delay-s", "0.3", "--arm-delay-s", "3", *FAST
    )
    with vehicle(sim.address) as v:
        v.start(1.0, np.array([1.0, 1.0, 1.5]))
        assert v.link.state.mode == "OFFBOARD" and v.link.state.armed
        assert np.linalg.norm(v.position() - [1.0, 1.0, 1.5]) < 0.2
        refusals = [r.message for r in caplog.records if "arm refused" in r.message]
        assert refusals and "ekf2" in refusals[0]
        assert "not possible" not in sim.log(), "setpoints streamed before OFFBOARD was asked"
        sent0 = v.setpoints_sent
        time.sleep(1.0)  # PX4 leaves OFFBOARD after about 1 s without setpoints
        assert v.setpoints_sent - sent0 >= 7, "the stream goes on with no agent target"
    sim.wait_for("disarmed after landing")


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_startup_ends_at_once_when_the_autopilot_lands_on_its_own(vehicle_sim, autopilot):
    # a starved PX4 SITL lost its sensors right after arming and landed: start-up used to wait
    # out its whole flight timeout (30 s) before it said why
    sim = vehicle_sim(
        "udp", "--autopilot", autopilot, "--estimator-delay-s", "0.3", "--arm-delay-s", "0",
        "--failsafe-after-s", "0.3",
    )  # fmt: skip
    with vehicle(sim.address) as v:
        t0 = time.monotonic()
        with pytest.raises(StartupError) as failed:
            v.start(2.0)
        waited = time.monotonic() - t0
    guided = "OFFBOARD" if autopilot == "px4" else "GUIDED"
    assert f"left {guided} for LAND" in str(failed.value), failed.value
    assert "No valid data from Baro 0" in str(failed.value), failed.value
    assert waited < v.cfg.flight_timeout_s / 3, waited

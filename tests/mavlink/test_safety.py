"""The MAVLink link's pure parts: geofence, command check, speed limit, failsafe, frames, autopilots."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mavlink.autopilot import Flavour, estimator_ready, flavour_of, retryable
from mavlink.failsafe import Failsafe, FailsafeState
from mavlink.frames import enu_to_ned, ned_to_enu
from mavlink.link import euler_to_quaternion
from mavlink.mav import check_address, mavlink
from mavlink.safety import CommandRejected, Geofence, check_target, step_towards
from world_procs.vehicle import quad_grid

FENCE = Geofence((-0.5, -0.5, 0.5), (2.5, 2.5, 2.5))


def test_geofence_clamps_outside_targets_onto_its_surface():
    inside = np.array([1.0, 2.0, 1.5])
    same, moved = FENCE.clamp(inside)
    assert not moved
    np.testing.assert_array_equal(same, inside)
    clamped, moved = FENCE.clamp(np.array([9.0, -3.0, 0.0]))
    assert moved
    np.testing.assert_allclose(clamped, [2.5, -0.5, 0.5])
    assert not FENCE.clamp(clamped)[1]  # on the surface: inside


def test_geofence_refuses_an_inverted_box_and_one_below_ground():
    with pytest.raises(ValueError, match="below high"):
        Geofence((0.0, 0.0, 1.0), (1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="ground"):
        Geofence((0.0, 0.0, -1.0), (1.0, 1.0, 1.0))


@pytest.mark.parametrize(
    ("target", "why"),
    [
        ([float("nan"), 0.0, 1.0], "finite"),
        ([0.0, float("inf"), 1.0], "finite"),
        ([0.0, 1.0], "shape"),
        ("north", "not a position"),
    ],
)
def test_bad_targets_are_rejected(target, why):
    with pytest.raises(CommandRejected, match=why):
        check_target(target)


def test_the_setpoint_walks_no_faster_than_the_speed_limit():
    current, goal = np.zeros(3), np.array([3.0, 4.0, 0.0])  # 5 m away
    nxt = step_towards(current, goal, max_speed=2.0, dt=0.1)
    assert np.linalg.norm(nxt - current) == pytest.approx(0.2)
    np.testing.assert_allclose(nxt / np.linalg.norm(nxt), goal / 5.0)
    near = step_towards(np.array([2.95, 4.0, 0.0]), goal, max_speed=2.0, dt=0.1)
    np.testing.assert_array_equal(near, goal)


def test_failsafe_holds_on_agent_silence_then_lands():
    fs = Failsafe(agent_timeout_s=1.0, land_after_s=2.0)
    assert not fs.update(0.5, last_target=0.0, agent_gone=False, link_ok=True)
    assert fs.update(1.5, 0.0, False, True) and fs.state is FailsafeState.HOLD
    assert "no target" in fs.reason
    assert not fs.update(3.0, 0.0, False, True)
    assert fs.update(3.6, 0.0, False, True) and fs.state is FailsafeState.LAND
    assert not fs.update(9.0, 8.9, False, True), "landing is final"
    assert fs.state is FailsafeState.LAND


def test_failsafe_resumes_when_the_agent_comes_back_before_landing():
    fs = Failsafe(1.0, 5.0)
    fs.update(2.0, 0.0, agent_gone=True, link_ok=True)
    assert fs.state is FailsafeState.HOLD and fs.reason == "agent gone"
    assert fs.update(2.5, 2.4, agent_gone=False, link_ok=True)
    assert fs.state is FailsafeState.NORMAL


def test_failsafe_holds_on_a_lost_link_even_with_the_agent_talking():
    fs = Failsafe(1.0, 1.0)
    fs.update(0.1, 0.1, False, link_ok=False)
    assert fs.state is FailsafeState.HOLD and "link" in fs.reason
    fs.update(1.2, 1.2, False, link_ok=False)
    assert fs.state is FailsafeState.LAND


def test_frames_match_the_worlds_and_invert():
    v = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(enu_to_ned(v), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(ned_to_enu(enu_to_ned(v)), v)
    np.testing.assert_array_equal(enu_to_ned(v), quad_grid.enu_to_ned(v))


def test_attitude_level_and_facing_north_is_a_quarter_turn_in_enu():
    q = euler_to_quaternion(0.0, 0.0, 0.0)  # NED yaw 0: nose north = ENU heading +90 deg
    np.testing.assert_allclose(q, [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    q_east = euler_to_quaternion(0.0, 0.0, math.pi / 2)  # nose east = ENU heading 0
    np.testing.assert_allclose(q_east, [1.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_autopilot_flavours_and_refusals():
    assert flavour_of(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) is Flavour.ARDUPILOT
    assert flavour_of(mavlink.MAV_AUTOPILOT_PX4).guided_mode == "OFFBOARD"
    assert Flavour.PX4.setpoints_before_mode and not Flavour.ARDUPILOT.setpoints_before_mode
    with pytest.raises(ValueError, match="neither ArduPilot"):
        flavour_of(mavlink.MAV_AUTOPILOT_GENERIC)
    assert retryable("PreArm: Need Position Estimate")
    assert not retryable("PreArm: Throttle below failsafe")
    ready = (
        mavlink.EKF_ATTITUDE
        | mavlink.EKF_VELOCITY_HORIZ
        | mavlink.EKF_VELOCITY_VERT
        | mavlink.EKF_POS_HORIZ_REL
        | mavlink.EKF_POS_VERT_ABS
    )
    assert estimator_ready(ready)
    assert not estimator_ready(ready | mavlink.EKF_CONST_POS_MODE)
    assert not estimator_ready(mavlink.EKF_ATTITUDE)


@pytest.mark.parametrize("address", ["tcp:127.0.0.1:5760", "udpin:0.0.0.0:14550", "/dev/ttyACM0"])
def test_addresses_pymavlink_opens_are_accepted(address):
    assert check_address(address) == address


@pytest.mark.parametrize("address", ["tcp:127.0.0.1", "127.0.0.1:5760", "udpout::x"])
def test_malformed_addresses_say_how_to_write_them(address):
    with pytest.raises(ValueError, match="HOST:PORT"):
        check_address(address)

"""The vehicle: start-up, position setpoints at a steady rate, the failsafe, and landing.

`Vehicle.start` runs the start-up sequence (wait for the vehicle, ask for telemetry, wait for
a position estimate, guided mode, arm, take off, fly to the first target), each step checked
by its COMMAND_ACK, with refusals that time cures retried; once armed, a vehicle that leaves
the guided mode or disarms (the autopilot's failsafe, a pilot) ends it at once. A streaming
thread then sends SET_POSITION_TARGET_LOCAL_NED at `setpoint_hz` whatever the agent does
(autopilots leave guided control when setpoints stop), walking the setpoint towards the target
no faster than `max_speed`; every target is checked and clamped into the geofence first. If the
agent or the link goes silent the failsafe holds, then lands; `land_and_disarm` ends every run.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Annotated, Any

import numpy as np
import tyro

from schemas.errors import BeccaError

from .autopilot import Flavour, RetryPolicy, estimator_ready, flavour_of, retryable
from .failsafe import Failsafe, FailsafeState
from .frames import enu_to_ned
from .link import CommandFailed, LinkError, MavLink
from .mav import mavlink
from .safety import Geofence, check_target, step_towards

__all__ = ["StartupError", "Vehicle", "VehicleConfig"]

POSITION_ONLY = (
    mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)
"""SET_POSITION_TARGET_LOCAL_NED type_mask: use x, y, z only."""
PX4_PRESTREAM_S = 1.0
"""Setpoints streamed before asking PX4 for OFFBOARD (it wants them flowing at > 2 Hz first)."""
MODE_CONFIRM_S = 3.0
"""Wait for the heartbeat to show a newly set mode."""
LANDED_ALTITUDE_M = 0.1
"""Height above the EKF origin under which a vehicle in LAND counts as on the ground."""
AIRBORNE_M = 0.3
"""Height above the EKF origin over which the vehicle is taken to be flying already."""
AUTO_DISARM_S = 3.0
"""Wait on the ground for the autopilot's own disarm (its landing detector) before commanding it."""
DISARM_RETRY_S = 0.5
"""Pause before asking again to disarm when the autopilot has not detected its landing yet."""
IN_AIR = (
    mavlink.MAV_LANDED_STATE_IN_AIR,
    mavlink.MAV_LANDED_STATE_TAKEOFF,
    mavlink.MAV_LANDED_STATE_LANDING,
)
"""EXTENDED_SYS_STATE landed states of a vehicle that is flying."""
POSITION_FRESH_S = 1.0
"""Age under which a LOCAL_POSITION_NED still counts as the vehicle's position."""


class StartupError(BeccaError):
    """The start-up sequence could not finish; the message says which step and why."""


@dataclass
class VehicleConfig:
    """How the link reaches and protects the vehicle.

    The vehicle world process takes its flags from here (`world_procs.nodes.vehicle_world`):
    the address is `--vehicle`, and the geofence is the world's to set, not a flag.
    """

    address: Annotated[str, tyro.conf.arg(name="vehicle")] = "tcp:127.0.0.1:5760"
    """The vehicle's MAVLink address (pymavlink's): udpin:HOST:PORT, udpout:HOST:PORT,
    tcp:HOST:PORT or a serial device."""
    baud: int = 57600
    """Serial baud rate."""
    geofence_low: Annotated[tuple[float, float, float], tyro.conf.Suppress] = (-0.5, -0.5, 0.5)
    """Lowest corner of the geofence box, ENU m from the EKF origin (mavlink3d sets its grid's)."""
    geofence_high: Annotated[tuple[float, float, float], tyro.conf.Suppress] = (2.5, 2.5, 2.5)
    """Highest corner of the geofence box, ENU m."""
    max_speed: float = 3.0
    """Largest speed of the streamed setpoint, m/s."""
    setpoint_hz: float = 10.0
    """Setpoint stream rate (>= 5 Hz: guided modes time out without setpoints)."""
    telemetry_hz: float = 20.0
    """Rate asked for position, attitude and estimator reports."""
    agent_timeout_s: float = 3.0
    """Hold position when no target came for this long."""
    land_after_s: float = 5.0
    """Land when the silence lasts this much longer."""
    link_timeout_s: float = 3.0
    """Vehicle heartbeat silence that counts as a lost link."""
    connect_timeout_s: float = 30.0
    """Longest wait for the vehicle's first heartbeat."""
    estimator_timeout_s: float = 120.0
    """Longest wait for a usable position estimate."""
    flight_timeout_s: float = 30.0
    """Longest wait for take-off, the first target, or landing."""
    arrive_m: float = 0.2
    """Distance to a target that counts as arrived during start-up."""
    retry: RetryPolicy = field(default_factory=RetryPolicy)
    """Retries of refused mode changes and arming."""

    def __post_init__(self) -> None:
        if self.setpoint_hz < 5:
            raise ValueError(
                f"setpoint_hz must be >= 5 (guided modes time out), got {self.setpoint_hz}"
            )
        if self.max_speed <= 0:
            raise ValueError(f"max_speed must be > 0 m/s, got {self.max_speed}")


class Vehicle:
    """One vehicle flown through the MAVLink link; use as a context manager (it lands on exit)."""

    def __init__(
        self,
        cfg: VehicleConfig,
        log: logging.Logger | None = None,
        abort: threading.Event | None = None,
    ) -> None:
        """Opens the link and starts the setpoint thread (it streams once `start` says so).

        Args:
            cfg: Address and safety limits.
            log: Where events go (default: the `mavlink` logger).
            abort: Set (by a signal handler) to give up a start-up in progress.
        """
        self.cfg = cfg
        self.abort = abort or threading.Event()
        self._starting = False
        self._started_at = 0.0
        self._flying_mode: str | None = None
        """The guided mode, armed in, that start-up's later steps need the vehicle to keep."""
        self.log = log or logging.getLogger("mavlink")
        self.fence = Geofence(cfg.geofence_low, cfg.geofence_high)
        self.link = MavLink(cfg.address, cfg.baud, self.log)
        self.failsafe = Failsafe(cfg.agent_timeout_s, cfg.land_after_s)
        self.flavour: Flavour | None = None
        self._lock = threading.Lock()
        self._goal: np.ndarray | None = None
        """Where the setpoint walks to: the agent's target, or the hold point."""
        self._wanted: np.ndarray | None = None
        """The agent's latest target, flown again once a hold clears."""
        self._setpoint: np.ndarray | None = None
        self._last_target = time.monotonic()
        self._agent_gone = False
        self._agent_expected = False
        """False until `expect_agent`: before a run starts, silence is no reason to land."""
        self._guarding = False
        """True once flying: the failsafe watches the agent and the link."""
        self._streaming = False
        """True while the streaming thread sends setpoints (after take-off on ArduPilot)."""
        self._wake = threading.Event()
        self._stop = threading.Event()
        self.landed = False
        self.link_ok = True
        """The vehicle's heartbeat is fresh (logged when it changes)."""
        self.setpoints_sent = 0
        self.clamped = 0
        self.rejected = 0
        self.startup_s = 0.0
        self._streamer = threading.Thread(target=self._stream, name="setpoints", daemon=True)
        self._streamer.start()

    def __enter__(self) -> Vehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- start-up --------------------------------------------------------------------------

    def start(self, altitude: float, first_target: np.ndarray | None = None) -> float:
        """Runs the start-up sequence, taking off to `altitude` (m); returns its seconds.

        Args:
            altitude: Take-off height above the EKF origin, m (inside the geofence).
            first_target: Where to fly after take-off (ENU, m; default: straight above).

        Raises:
            StartupError: A step failed for good; the message names it and the vehicle's words.
        """
        t0 = time.monotonic()
        cfg, link = self.cfg, self.link
        self._starting, self._started_at = True, t0
        try:
            link.wait_heartbeat(cfg.connect_timeout_s)
            self.flavour = flavour_of(link.state.autopilot)
            self.log.info("start-up: %s vehicle, asking for telemetry", self.flavour.value)
            for message_id in self.flavour.telemetry:
                rate = 1.0 if message_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS else cfg.telemetry_hz
                try:
                    link.request_interval(message_id, rate)
                except CommandFailed as e:
                    self.log.warning("start-up: message %d not streamed: %s", message_id, e)
            self._wait_estimator()
            here = link.state.position.copy()
            self._set_setpoint(here)  # hold on the ground while modes change
            if self.flavour.setpoints_before_mode:
                self._streaming = True
                time.sleep(PX4_PRESTREAM_S)
            self._retry("set mode", lambda: self.set_mode(self.flavour.guided_mode))
            self._retry("arm", self._arm)
            self._flying_mode = self.flavour.guided_mode
            self._take_off(altitude)
            above = np.array([*link.state.position[:2], altitude])
            target = self._fenced(check_target(above if first_target is None else first_target))
            self._streaming = True
            self.log.info("start-up: flying to the first target %s", np.round(target, 2).tolist())
            self._goal = target
            self._wait(lambda: self._near(target), "reach the first target")
        except (LinkError, CommandFailed, ValueError) as e:
            raise StartupError(f"vehicle start-up failed: {e}") from None
        finally:
            self._starting, self._flying_mode = False, None
        with self._lock:
            self._last_target = time.monotonic()
            self._guarding = True
        self.startup_s = time.monotonic() - t0
        self.log.info("start-up done in %.2f s", self.startup_s)
        return self.startup_s

    def _wait_estimator(self) -> None:
        link, t0 = self.link, time.monotonic()

        def ready() -> bool:
            s, now = link.state, time.monotonic()
            fresh = now - s.position_at < POSITION_FRESH_S
            if s.ekf_at == 0.0:  # PX4 may not send EKF_STATUS_REPORT: a position is its word
                return fresh and self.flavour is Flavour.PX4
            return fresh and estimator_ready(s.ekf_flags)

        self._wait(ready, "get a position estimate", self.cfg.estimator_timeout_s)
        self.log.info("start-up: estimator ready after %.2f s", time.monotonic() - t0)

    def _retry(self, what: str, step: Any) -> None:
        policy = self.cfg.retry
        for attempt in range(1, policy.attempts + 1):
            try:
                step()
                return
            except CommandFailed as e:
                if not any(retryable(t) for t in e.texts) or attempt == policy.attempts:
                    raise StartupError(f"vehicle start-up: {what} refused for good: {e}") from None
                self.log.warning(
                    "start-up: %s refused (try %d of %d), retrying in %g s: %s",
                    what,
                    attempt,
                    policy.attempts,
                    policy.wait_s,
                    e,
                )
                if self.abort.wait(policy.wait_s):
                    raise StartupError(
                        f"start-up given up (stopping) while retrying {what}"
                    ) from None

    def _arm(self) -> None:
        if self.link.state.armed:
            self.log.info("start-up: already armed")
            return
        self.link.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        self._wait(lambda: self.link.state.armed, "show armed in its heartbeat", MODE_CONFIRM_S)
        self.log.info("start-up: armed")

    def _take_off(self, altitude: float) -> None:
        here = self.link.state.position.copy()
        above = np.array([here[0], here[1], altitude])
        if self._airborne():  # a restarted link finds the vehicle flying: fly on from here
            self.log.info("start-up: already airborne at %.2f m, no take-off", here[2])
            self._set_setpoint(here)
            return
        if self.flavour is Flavour.ARDUPILOT:
            self.link.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude)
        else:
            self._goal = above
        self.log.info("start-up: taking off to %.2f m", altitude)
        self._wait(
            lambda: abs(self.link.state.position[2] - altitude) < self.cfg.arrive_m, "take off"
        )
        self._set_setpoint(self.link.state.position.copy())

    def set_mode(self, name: str) -> None:
        """Asks for flight mode `name` (pymavlink's names) and waits for the heartbeat to show it."""
        mapping = self.link.conn.mode_mapping()
        if not mapping or name not in mapping:
            raise StartupError(f"the vehicle has no mode {name!r}")
        if self.flavour is Flavour.PX4:
            base, main, sub = mapping[name]
            self.link.command(mavlink.MAV_CMD_DO_SET_MODE, base, main, sub)
        else:
            self.link.command(
                mavlink.MAV_CMD_DO_SET_MODE,
                mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                mapping[name],
            )
        self._wait(lambda: self.link.state.mode == name, f"show mode {name}", MODE_CONFIRM_S)
        self.log.info("mode %s", name)

    def _wait(self, done: Any, what: str, timeout_s: float | None = None) -> None:
        timeout_s = self.cfg.flight_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        while not done():
            if self._starting and self.abort.is_set():
                raise StartupError(f"start-up given up (stopping) before the vehicle could {what}")
            if self._flying_mode is not None:
                self._check_still_flying(what)
            if time.monotonic() > deadline:
                texts = self.link.texts_since(deadline - timeout_s)
                raise StartupError(
                    f"vehicle did not {what} within {timeout_s:g} s"
                    + (f" (vehicle said: {'; '.join(texts)})" if texts else "")
                )
            if self.link.heartbeat_age() > self.cfg.link_timeout_s:
                raise LinkError(f"vehicle link silent for {self.link.heartbeat_age():.1f} s")
            time.sleep(0.02)

    def _check_still_flying(self, what: str) -> None:
        """Ends start-up at once where the autopilot left the guided mode or disarmed.

        Its own failsafe does that (a starved PX4 SITL lost its simulated sensors after arming
        and landed), and so does a pilot's switch; waiting out `flight_timeout_s` then only
        delays the error, and the autopilot's words are what says why.
        """
        s = self.link.state
        if s.mode == self._flying_mode and s.armed:
            return
        change = f"left {self._flying_mode} for {s.mode}" if s.armed else f"disarmed in {s.mode}"
        texts = self.link.texts_since(self._started_at)
        raise StartupError(
            f"the vehicle {change} before it could {what} (its failsafe or a pilot took over)"
            + (f" (vehicle said: {'; '.join(texts[-5:])})" if texts else "")
        )

    def _airborne(self) -> bool:
        """In the air by the autopilot's landed state, or else by height."""
        s = self.link.state
        if s.landed_state != mavlink.MAV_LANDED_STATE_UNDEFINED:
            return s.landed_state in IN_AIR
        return s.position[2] > AIRBORNE_M

    def _on_ground(self) -> bool:
        """On the ground by the autopilot's landed state, or else by height."""
        s = self.link.state
        if s.landed_state != mavlink.MAV_LANDED_STATE_UNDEFINED:
            return s.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
        return s.position[2] < LANDED_ALTITUDE_M

    def _near(self, p: np.ndarray) -> bool:
        return float(np.linalg.norm(self.link.state.position - p)) < self.cfg.arrive_m

    # --- flying ----------------------------------------------------------------------------

    def _fenced(self, p: np.ndarray) -> np.ndarray:
        clamped, moved = self.fence.clamp(p)
        if moved:
            self.clamped += 1
            self.log.warning(
                "geofence: target %s clamped to %s",
                np.round(p, 3).tolist(),
                np.round(clamped, 3).tolist(),
            )
        return clamped

    def go_to(self, target: object) -> np.ndarray | None:
        """Makes `target` (ENU, m) the goal; returns the goal flown to, or None if refused.

        A malformed target is rejected (logged and counted) and never reaches the vehicle; one
        outside the geofence is clamped onto it. Each call tells the failsafe the agent lives;
        while the failsafe holds (a lost link, a vanished agent) the target is kept, and flown
        only once the hold clears.
        """
        try:
            p = check_target(target)
        except BeccaError as e:
            self.rejected += 1
            self.log.warning("rejected target: %s", e)
            return None
        goal = self._fenced(p)
        with self._lock:
            self._last_target = time.monotonic()
            self._wanted = goal
            if self.failsafe.state is FailsafeState.NORMAL:  # a hold lasts until cleared
                self._goal = goal
        self._wake.set()
        return goal

    @property
    def last_target_at(self) -> float:
        """When (time.monotonic) the agent last gave a target: its silence is timed from here."""
        with self._lock:
            return self._last_target

    def expect_agent(self) -> None:
        """The run starts: from now on a target must come every `agent_timeout_s`."""
        with self._lock:
            self._agent_expected = True
            self._last_target = time.monotonic()

    def agent_lost(self, gone: bool = True) -> None:
        """The agent's liveliness token went (True) or came back (False)."""
        with self._lock:
            self._agent_gone = gone

    def position(self) -> np.ndarray:
        """The vehicle's measured position, ENU m."""
        return self.link.state.position.copy()

    def _set_setpoint(self, p: np.ndarray) -> None:
        with self._lock:
            self._setpoint = p.copy()
            self._goal = p.copy()

    def _stream(self) -> None:
        """Sends setpoints on a fixed schedule (a late one does not delay the next).

        A new target is sent at once, between two scheduled setpoints.
        """
        period = 1.0 / self.cfg.setpoint_hz
        last = due = time.monotonic()
        while not self._stop.is_set():
            if not self._wake.wait(max(0.0, due - time.monotonic())):
                due = max(due + period, time.monotonic() - period)
            self._wake.clear()
            now = time.monotonic()
            dt, last = now - last, now
            try:
                self._stream_once(now, dt)
            except LinkError:
                pass  # the link logged it; the next setpoint tries again

    def _stream_once(self, now: float, dt: float) -> None:
        age = self.link.heartbeat_age()
        link_ok = age < self.cfg.link_timeout_s
        if link_ok != self.link_ok and self.link.state.heartbeat_at:
            self.link_ok = link_ok
            if link_ok:
                self.log.info("vehicle link back")
            else:
                self.log.warning("vehicle link lost: no heartbeat for %.1f s", age)
        with self._lock:
            if self._guarding:
                last = self._last_target if self._agent_expected else now
                if self.failsafe.update(now, last, self._agent_gone, link_ok):
                    self._on_failsafe()
            if not self._streaming or self._goal is None or self._setpoint is None:
                return
            if self.failsafe.state is FailsafeState.LAND:
                return
            self._setpoint = step_towards(self._setpoint, self._goal, self.cfg.max_speed, dt)
            ned = enu_to_ned(self._setpoint)
        s = self.link.state
        self.link.send(
            "set_position_target_local_ned",
            int(now * 1000) & 0xFFFFFFFF,
            s.system_id,
            s.component_id,
            mavlink.MAV_FRAME_LOCAL_NED,
            POSITION_ONLY,
            float(ned[0]),
            float(ned[1]),
            float(ned[2]),
            *([0.0] * 8),
        )
        self.setpoints_sent += 1

    def _on_failsafe(self) -> None:
        """Called under the lock when the failsafe changes state."""
        state = self.failsafe.state
        if state is FailsafeState.HOLD:  # the setpoint stops where it is: the measured
            # position may be stale (a lost downlink), and the vehicle tracks its setpoint
            here = self.link.state.position if self._setpoint is None else self._setpoint
            hold = self._fenced(here.copy())
            self._goal = hold
            self.log.warning(
                "failsafe HOLD at %s: %s", np.round(hold, 2).tolist(), self.failsafe.reason
            )
        elif state is FailsafeState.LAND:
            self.log.warning("failsafe LAND: %s", self.failsafe.reason)
            threading.Thread(target=self._failsafe_land, name="failsafe-land", daemon=True).start()
        else:
            if self._wanted is not None:
                self._goal = self._wanted
            self.log.info("failsafe cleared: %s", self.failsafe.reason)

    def _failsafe_land(self) -> None:
        """Asks for LAND until the vehicle shows it (the link may be coming back)."""
        land = (self.flavour or Flavour.ARDUPILOT).land_mode
        while not self._stop.is_set() and self.link.state.mode != land:
            try:
                self.set_mode(land)
            except (LinkError, CommandFailed, StartupError) as e:
                self.log.warning("failsafe: LAND not confirmed yet: %s", e)
                time.sleep(0.5)

    # --- ending ----------------------------------------------------------------------------

    def land_and_disarm(self) -> None:
        """Lands where the vehicle is and disarms it; idempotent, and logs rather than raises."""
        if self.landed:
            return
        with self._lock:
            self._guarding = False
            self._streaming = False
        s = self.link.state
        try:
            if s.armed and s.mode != "LAND":
                self.log.info("landing")
                self.set_mode("LAND")
            self._wait(lambda: not s.armed or self._on_ground(), "land")
            if s.armed:  # on the ground: the autopilot disarms by itself, or we do
                deadline = time.monotonic() + AUTO_DISARM_S
                while s.armed and time.monotonic() < deadline:
                    time.sleep(0.05)
            if s.armed:
                self._disarm()
            self.landed = True
            self.log.info("landed and disarmed")
        except (LinkError, CommandFailed, StartupError) as e:
            self.log.error("landing did not finish: %s (land the vehicle by hand)", e)

    def _disarm(self) -> None:
        """Disarms on the ground, asking again while the autopilot says it has not landed yet.

        PX4's land detector needs seconds after touch-down ("Disarming denied: not landed").
        """
        deadline = time.monotonic() + self.cfg.flight_timeout_s
        while True:
            try:
                self.link.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
                break
            except CommandFailed as e:
                if e.result != mavlink.MAV_RESULT_TEMPORARILY_REJECTED:
                    raise
                if time.monotonic() > deadline:
                    raise
                if not self.link.state.armed:  # it disarmed by itself meanwhile
                    return
                time.sleep(DISARM_RETRY_S)
        self._wait(lambda: not self.link.state.armed, "disarm", MODE_CONFIRM_S)

    def stats(self) -> dict[str, Any]:
        """The link's numbers for the world's stats."""
        return {
            "setpoints_sent": self.setpoints_sent,
            "geofence_clamps": self.clamped,
            "rejected_targets": self.rejected,
            "failsafe": self.failsafe.state.value,
            "vehicle_mode": self.link.state.mode,
            "vehicle_armed": self.link.state.armed,
            "startup_s": round(self.startup_s, 3),
        }

    def close(self) -> None:
        """Lands and disarms if still flying, then closes the link; idempotent."""
        if self._stop.is_set():
            return
        if self.link.state.armed:
            self.land_and_disarm()
        self._stop.set()
        self._streamer.join(timeout=2.0)
        self.link.close()

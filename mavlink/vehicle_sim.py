"""A MAVLink 2 vehicle simulator that answers as ArduCopter does: for tests, never for flight.

It listens on one address (udpin:HOST:PORT or tcpin:HOST:PORT) and behaves as an autopilot:
a 1 Hz heartbeat with mode and armed state; telemetry (LOCAL_POSITION_NED, ATTITUDE,
EKF_STATUS_REPORT, SYS_STATUS) only at the intervals asked for with SET_MESSAGE_INTERVAL;
a COMMAND_ACK for every command; arming refused with "PreArm: Need Position Estimate" until
its estimator is ready `--estimator-delay-s` after start; GUIDED, LAND and STABILIZE modes;
take-off with MAV_CMD_NAV_TAKEOFF; position setpoints followed by simple point-mass dynamics
(a speed- and acceleration-limited P controller); a guided timeout that stops the vehicle when
setpoints stop; LAND descends and disarms on touch-down. `--autopilot px4` answers as PX4
instead: OFFBOARD refused unless setpoints are already streaming, take-off by a setpoint, no
EKF_STATUS_REPORT, and a lost offboard stream switches to LOITER. `--mute-after-s` and `--mute-for-s`
silence everything it sends for a while (a lost downlink), to test the link's failsafe;
`--failsafe-after-s` has the autopilot lose its sensors and land on its own, to test a start-up
that the autopilot breaks off.
"""

from __future__ import annotations

import logging
import signal
import sys
import time

import numpy as np
import tyro

from .mav import mavlink, mavutil
from .sim_config import SimConfig

__all__ = ["SimConfig", "VehicleSim", "main"]

SIM_HZ = 100.0
"""Dynamics and scheduler rate."""
HEARTBEAT_S = 1.0
"""Autopilots send their heartbeat at 1 Hz."""
GUIDED_TIMEOUT_S = 3.0
"""ArduCopter's guided timeout: with no new setpoint for this long the vehicle stops."""
MODES = {"STABILIZE": 0, "GUIDED": 4, "LAND": 9}
"""The ArduCopter modes (custom_mode numbers) the simulator flies."""
PX4_MODES = ("POSCTL", "OFFBOARD", "LAND", "LOITER")
"""The PX4 modes it flies as PX4 (pymavlink's names; numbers from `mavutil.px4_map`)."""
OFFBOARD_LOSS_S = 1.0
"""PX4's COM_OF_LOSS_T: setpoint silence after which OFFBOARD is left (for LOITER here)."""
OFFBOARD_READY_S = 0.5
"""PX4 accepts OFFBOARD only if a setpoint came within this long."""
ESTIMATOR_READY = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_HORIZ_ABS
    | mavlink.EKF_POS_VERT_ABS
    | mavlink.EKF_PRED_POS_HORIZ_REL
    | mavlink.EKF_PRED_POS_HORIZ_ABS
)
"""EKF flags once the simulated estimator has a position."""
ESTIMATOR_STARTING = mavlink.EKF_ATTITUDE | mavlink.EKF_CONST_POS_MODE
"""EKF flags before: attitude only, constant-position mode (no position yet)."""
FORCE_DISARM = 21196
"""COMPONENT_ARM_DISARM param2 that disarms in flight (ArduPilot's magic number)."""


class VehicleSim:
    """The simulated autopilot's state and its answers."""

    def __init__(self, cfg: SimConfig, log: logging.Logger) -> None:
        self.cfg = cfg
        self.log = log
        self.conn = mavutil.mavlink_connection(cfg.listen, source_system=1, source_component=1)
        self.t0 = time.monotonic()
        self.px4 = cfg.autopilot == "px4"
        self.guided = "OFFBOARD" if self.px4 else "GUIDED"
        """The mode that follows position setpoints."""
        self.last_any_setpoint = -1e9
        self.mode = "POSCTL" if self.px4 else "STABILIZE"
        self.armed = False
        self.armed_at = 0.0
        self.pos = np.zeros(3)
        """NED, m."""
        self.vel = np.zeros(3)
        self.target: np.ndarray | None = None
        self.last_setpoint = 0.0
        self.stopped = False
        self.intervals: dict[int, float] = {}
        self.next_send: dict[int, float] = {}
        self.next_heartbeat = 0.0
        self.setpoints = 0
        self.report_at = 0.0
        self.report_count = 0
        self.estimator_logged = False
        self.failed = False
        """Whether the configured sensor failsafe has fired (`--failsafe-after-s`)."""

    def now(self) -> float:
        """Seconds since start."""
        return time.monotonic() - self.t0

    def estimator_ready(self) -> bool:
        """The simulated EKF has a position once its start-up delay is over."""
        return self.now() >= self.cfg.estimator_delay_s

    def muted(self) -> bool:
        """True during the configured downlink silence."""
        c = self.cfg
        if not c.mute_after_s or not self.armed_at:
            return False
        since = time.monotonic() - self.armed_at - c.mute_after_s
        return 0.0 <= since < c.mute_for_s

    def send(self, name: str, *args: object) -> None:
        """Sends one message unless muted."""
        if not self.muted():
            getattr(self.conn.mav, f"{name}_send")(*args)

    def text(self, severity: int, text: str) -> None:
        """Sends and logs a STATUSTEXT."""
        self.log.info("says: %s", text)
        self.send("statustext", severity, text.encode()[:50])

    def ack(self, command: int, result: int) -> None:
        """Sends COMMAND_ACK."""
        self.send("command_ack", command, result)

    # --- inputs ----------------------------------------------------------------------------

    def on_message(self, msg: object) -> None:
        """Dispatches one received message."""
        kind = msg.get_type()  # type: ignore[attr-defined]
        if kind == "COMMAND_LONG":
            self.on_command(msg)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.on_setpoint(msg)

    def on_command(self, m: object) -> None:
        """Answers a COMMAND_LONG as ArduCopter would."""
        cmd = int(m.command)  # type: ignore[attr-defined]
        p = [m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7]  # type: ignore[attr-defined]
        ok, failed = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_FAILED
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id, interval_us = int(p[0]), p[1]
            if self.px4 and msg_id == mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
                self.ack(cmd, mavlink.MAV_RESULT_UNSUPPORTED)  # PX4 has ESTIMATOR_STATUS instead
                return
            if interval_us < 0:
                self.intervals.pop(msg_id, None)
            else:
                self.intervals[msg_id] = max(interval_us, 1e4) / 1e6 if interval_us else 0.25
                self.next_send[msg_id] = 0.0
            self.log.info("message %d every %s", msg_id, self.intervals.get(msg_id, "never"))
            self.ack(cmd, ok)
        elif cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            self.ack(cmd, self.arm() if p[0] == 1 else self.disarm(p[1] == FORCE_DISARM))
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            name = self.mode_named(p)
            if name is None:
                self.ack(cmd, mavlink.MAV_RESULT_UNSUPPORTED)
            elif name == self.guided and not self.estimator_ready():
                self.text(
                    mavlink.MAV_SEVERITY_WARNING, f"Mode change failed: {name} needs position"
                )
                self.ack(cmd, failed)
            elif name == "OFFBOARD" and self.now() - self.last_any_setpoint > OFFBOARD_READY_S:
                self.text(mavlink.MAV_SEVERITY_WARNING, "Switching to Offboard is not possible")
                self.ack(cmd, failed)
            else:
                self.set_mode(name)
                self.ack(cmd, ok)
        elif cmd == mavlink.MAV_CMD_NAV_TAKEOFF and not self.px4:
            if self.mode != "GUIDED" or not self.armed:
                self.ack(cmd, failed)
            else:
                self.target = np.array([self.pos[0], self.pos[1], -float(p[6])])
                self.last_setpoint = self.now()
                self.stopped = False
                self.log.info("taking off to %.2f m", p[6])
                self.ack(cmd, ok)
        else:
            self.ack(cmd, mavlink.MAV_RESULT_UNSUPPORTED)

    def arm(self) -> int:
        """Arms, or refuses as ArduCopter does while the estimator has no position."""
        if self.now() < self.cfg.estimator_delay_s + self.cfg.arm_delay_s:
            refusal = (
                "Arming denied: ekf2 missing data" if self.px4 else "PreArm: Need Position Estimate"
            )
            self.text(mavlink.MAV_SEVERITY_CRITICAL, refusal)
            self.log.info("arming refused: estimator not ready")
            return mavlink.MAV_RESULT_FAILED
        if not self.armed:
            self.armed, self.armed_at = True, time.monotonic()
            self.log.info("armed in %s", self.mode)
            self.next_heartbeat = 0.0
        return mavlink.MAV_RESULT_ACCEPTED

    def disarm(self, force: bool) -> int:
        """Disarms on the ground (or anywhere when forced)."""
        if self.pos[2] < -0.1 and not force:
            self.text(mavlink.MAV_SEVERITY_WARNING, "Disarm refused: flying")
            return mavlink.MAV_RESULT_DENIED
        self.do_disarm("by command")
        return mavlink.MAV_RESULT_ACCEPTED

    def do_disarm(self, why: str) -> None:
        """Disarms and stops the rotors."""
        if self.armed:
            self.armed = False
            self.target = None
            self.next_heartbeat = 0.0
            self.log.info("disarmed %s", why)

    def mode_named(self, p: list[float]) -> str | None:
        """The mode a DO_SET_MODE asks for (ArduPilot: param2; PX4: main and sub mode)."""
        if not self.px4:
            return {v: k for k, v in MODES.items()}.get(int(p[1]))
        name = mavutil.interpret_px4_mode(0, (int(p[1]) << 16) | (int(p[2]) << 24))
        return name if name in PX4_MODES else None

    def custom_mode(self) -> int:
        """The heartbeat's custom_mode for the current mode."""
        if not self.px4:
            return MODES[self.mode]
        _, main, sub = mavutil.px4_map[self.mode]
        return (main << 16) | (sub << 24)

    def set_mode(self, name: str) -> None:
        """Changes mode; entering GUIDED holds where the vehicle is."""
        if name != self.mode:
            self.log.info("mode %s", name)
            self.next_heartbeat = 0.0  # announce the change at once
        self.mode = name
        if name in ("GUIDED", "LOITER") and self.pos[2] < -0.1:
            self.target = self.pos.copy()
        self.stopped = False

    def on_setpoint(self, m: object) -> None:
        """Follows a position setpoint in GUIDED while flying."""
        if m.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:  # type: ignore[attr-defined]
            return
        self.setpoints += 1
        self.report_count += 1
        self.last_any_setpoint = self.now()
        if self.mode == self.guided and self.armed and (self.px4 or self.pos[2] < -0.1):
            self.target = np.array([m.x, m.y, m.z])  # type: ignore[attr-defined]
            self.last_setpoint = self.now()
            if self.stopped:
                self.log.info("setpoints again: following")
            self.stopped = False

    # --- time ------------------------------------------------------------------------------

    def physics(self, dt: float) -> None:
        """Point-mass dynamics towards the target, or a straight descent in LAND."""
        c = self.cfg
        if not self.armed:
            self.vel[:] = 0.0
            return
        if self.mode == "LAND":
            want = np.array([0.0, 0.0, c.land_speed])
        elif self.target is not None:
            if self.mode == "OFFBOARD" and self.now() - self.last_setpoint > OFFBOARD_LOSS_S:
                self.text(mavlink.MAV_SEVERITY_WARNING, "Offboard signal lost: holding")
                self.set_mode("LOITER")
            if self.mode == "GUIDED" and self.now() - self.last_setpoint > GUIDED_TIMEOUT_S:
                if not self.stopped:
                    self.stopped = True
                    self.target = self.pos.copy()
                    self.text(mavlink.MAV_SEVERITY_WARNING, "Guided: no setpoints, stopping")
            err = self.target - self.pos
            want = c.kp * err
            speed = float(np.linalg.norm(want))
            if speed > c.max_speed:
                want *= c.max_speed / speed
        else:
            want = np.zeros(3)
        dv = want - self.vel
        step = float(np.linalg.norm(dv))
        if step > c.max_accel * dt:
            dv *= c.max_accel * dt / step
        self.vel += dv
        self.pos += self.vel * dt
        if self.pos[2] >= 0.0:  # the ground
            self.pos[2] = 0.0
            self.vel[2] = min(self.vel[2], 0.0)
            if self.mode == "LAND":
                self.log.info("landed")
                self.do_disarm("after landing")

    def heartbeat(self) -> None:
        """The 1 Hz heartbeat: type, autopilot, mode and armed state."""
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
        )
        status = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
        self.send(
            "heartbeat",
            mavlink.MAV_TYPE_QUADROTOR,
            mavlink.MAV_AUTOPILOT_PX4 if self.px4 else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            base,
            self.custom_mode(),
            status,
        )

    def telemetry(self, msg_id: int) -> None:
        """Sends one telemetry message by id."""
        boot_ms = int(self.now() * 1000)
        if msg_id == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED and self.estimator_ready():
            self.send("local_position_ned", boot_ms, *self.pos.tolist(), *self.vel.tolist())
        elif msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE:
            self.send("attitude", boot_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        elif msg_id == mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
            flags = ESTIMATOR_READY if self.estimator_ready() else ESTIMATOR_STARTING
            self.send("ekf_status_report", flags, 0.1, 0.1, 0.1, 0.1, 0.1)
        elif msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            self.send("sys_status", 0, 0, 0, 500, 12600, -1, 90, 0, 0, 0, 0, 0, 0)

    def sensor_failsafe(self) -> None:
        """The configured sensor loss: once, that long after the first arming, say so and land."""
        c = self.cfg
        if self.failed or not c.failsafe_after_s or not self.armed_at:
            return
        if time.monotonic() - self.armed_at >= c.failsafe_after_s:
            self.failed = True
            self.text(mavlink.MAV_SEVERITY_CRITICAL, "Preflight Fail: No valid data from Baro 0")
            self.set_mode("LAND")

    def tick(self) -> None:
        """Sends whatever is due and reports the setpoint rate."""
        self.sensor_failsafe()
        now = self.now()
        if now >= self.next_heartbeat:
            self.next_heartbeat = now + HEARTBEAT_S
            self.heartbeat()
        for msg_id, interval in list(self.intervals.items()):
            if now >= self.next_send.get(msg_id, 0.0):
                self.next_send[msg_id] = now + interval
                self.telemetry(msg_id)
        if self.estimator_ready() and not self.estimator_logged:
            self.estimator_logged = True
            self.log.info("estimator ready")
        if now - self.report_at >= self.cfg.report_every_s:
            if self.report_count:
                self.log.info(
                    "setpoints: %.1f Hz over the last %.1f s",
                    self.report_count / (now - self.report_at),
                    now - self.report_at,
                )
            self.report_at, self.report_count = now, 0

    def run(self, stopping: list[bool]) -> None:
        """The loop: read everything waiting, step the dynamics, send what is due."""
        dt = 1.0 / SIM_HZ
        next_t = time.monotonic()
        while not stopping:
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self.on_message(msg)
            self.physics(dt)
            self.tick()
            next_t += dt
            time.sleep(max(0.0, next_t - time.monotonic()))


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m mavlink.vehicle_sim`."""
    return run_sim(tyro.cli(SimConfig, args=argv))


def run_sim(cfg: SimConfig) -> int:
    """Runs the simulator until SIGINT or SIGTERM (`becca vehicle-sim`); returns the exit code."""
    logging.basicConfig(
        level=cfg.log_level.upper(),
        format="%(asctime)s.%(msecs)03d vehicle-sim %(levelname)s %(message)s",
        datefmt="%H:%M:%S",
    )
    log = logging.getLogger("vehicle-sim")
    stopping: list[bool] = []

    def on_signal(signum: int, _frame: object) -> None:
        log.info("received %s, stopping", signal.Signals(signum).name)
        stopping.append(True)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    sim = VehicleSim(cfg, log)
    log.info(
        "listening on %s (as %s; estimator ready after %g s, arming after %g s)",
        cfg.listen,
        cfg.autopilot,
        cfg.estimator_delay_s,
        cfg.estimator_delay_s + cfg.arm_delay_s,
    )
    try:
        sim.run(stopping)
    finally:
        sim.conn.close()
        log.info(
            "stopped: %d setpoints received, %s",
            sim.setpoints,
            "armed" if sim.armed else "disarmed",
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

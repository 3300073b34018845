"""The MAVLink link: one connection, a 1 Hz GCS heartbeat, and the vehicle's state as it arrives.

A receive thread reads every message: the vehicle's heartbeat (mode, armed, autopilot), its
local position and attitude, its estimator flags, command acknowledgements and STATUSTEXT
(logged, and kept so a refusal can be reported with the vehicle's own words). `command` sends a
COMMAND_LONG and waits for its ACK, re-sending with a bumped confirmation on silence.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from schemas.errors import BeccaError

from .frames import ned_to_enu
from .mav import check_address, mavlink, mavutil

__all__ = ["CommandFailed", "LinkError", "MavLink", "VehicleState", "ACK_NAMES"]

GCS_HEARTBEAT_S = 1.0
"""The GCS heartbeat period: autopilots expect 1 Hz and trip their GCS failsafe without it."""
GCS_COMPONENT = mavlink.MAV_COMP_ID_MISSIONPLANNER
"""Our component id: a ground station, so autopilots route and accept our commands."""
ACK_TIMEOUT_S = 1.0
"""Wait for one COMMAND_ACK before sending the command again."""
ACK_TRIES = 3
"""Sends of one command before it counts as unanswered."""
STATUSTEXT_KEPT = 20
"""Recent STATUSTEXT lines kept to explain a refusal."""
ACK_NAMES = {
    v: k.removeprefix("MAV_RESULT_")
    for k, v in vars(mavlink).items()
    if k.startswith("MAV_RESULT_") and isinstance(v, int) and k != "MAV_RESULT_ENUM_END"
}


class LinkError(BeccaError):
    """The vehicle cannot be reached or stopped answering."""


class CommandFailed(BeccaError):
    """The vehicle refused a command (its ACK result and STATUSTEXT say why)."""

    def __init__(self, message: str, result: int | None, texts: list[str]) -> None:
        super().__init__(message)
        self.result = result
        self.texts = texts


@dataclass
class VehicleState:
    """What the vehicle last told us; times are `time.monotonic()` (0: never)."""

    heartbeat_at: float = 0.0
    autopilot: int = -1
    mav_type: int = -1
    system_id: int = 0
    component_id: int = 0
    armed: bool = False
    mode: str = "UNKNOWN"
    system_status: int = 0
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """ENU, m, from LOCAL_POSITION_NED."""
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """ENU, m/s."""
    position_at: float = 0.0
    attitude: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    """Quaternion (w, x, y, z) of the ENU body attitude (from ATTITUDE's roll, pitch, yaw)."""
    ekf_flags: int = 0
    ekf_at: float = 0.0
    battery_remaining: int = -1
    landed_state: int = mavlink.MAV_LANDED_STATE_UNDEFINED
    """From EXTENDED_SYS_STATE (UNDEFINED: the vehicle never said)."""


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(w, x, y, z) of the ENU body frame from MAVLink's NED/FRD roll, pitch, yaw (rad).

    FRD to FLU flips the body's y and z; NED to ENU swaps the world's axes. Roll keeps its sign,
    pitch and yaw change sign, and the heading turns from north-clockwise to east-anticlockwise.
    """
    r, p, y = roll, -pitch, math.pi / 2 - yaw
    cr, sr = math.cos(r / 2), math.sin(r / 2)
    cp, sp = math.cos(p / 2), math.sin(p / 2)
    cy, sy = math.cos(y / 2), math.sin(y / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


class MavLink:
    """A live MAVLink connection to one vehicle; use as a context manager."""

    def __init__(self, address: str, baud: int = 57600, log: logging.Logger | None = None) -> None:
        """Opens the connection and starts the heartbeat and receive threads.

        Args:
            address: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial device.
            baud: Serial baud rate (ignored for network addresses).
            log: Where events go (default: the `mavlink` logger).
        """
        self.log = log or logging.getLogger("mavlink")
        self.address = check_address(address)
        try:
            self.conn = mavutil.mavlink_connection(
                address,
                baud=baud,
                source_system=255,
                source_component=GCS_COMPONENT,
                autoreconnect=True,
            )
        except OSError as e:
            raise LinkError(f"cannot open vehicle link {address!r}: {e}") from None
        self.state = VehicleState()
        self.texts: collections.deque[tuple[float, int, str]] = collections.deque(
            maxlen=STATUSTEXT_KEPT
        )
        self._acks: dict[int, tuple[float, int]] = {}
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._failures: set[str] = set()
        """Ways (send, read) now failing: logged once, until they work again."""
        self.received: collections.Counter[str] = collections.Counter()
        self._threads = [
            threading.Thread(target=self._receive, name="mav-rx", daemon=True),
            threading.Thread(target=self._heartbeat, name="mav-hb", daemon=True),
        ]
        for t in self._threads:
            t.start()
        self.log.info("vehicle link open on %s", address)

    def __enter__(self) -> MavLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- sending ---------------------------------------------------------------------------

    def send(self, name: str, *args: object) -> None:
        """Sends one message by pymavlink's `<name>_send` (one thread at a time).

        Raises:
            LinkError: The message could not be written (the vehicle's end is gone).
        """
        with self._send_lock:
            try:
                getattr(self.conn.mav, f"{name}_send")(*args)
            except (OSError, AttributeError) as e:  # pymavlink's TCP reconnect to a closed
                # port fails with AttributeError (its socket is None by then)
                self._failing("send", e)
                raise LinkError(f"cannot send {name} to {self.address}: {e}") from None
            self._failing("send", None)

    def _failing(self, way: str, error: Exception | None) -> None:
        """Logs the first failure of a way (send or read) and its recovery, not every retry."""
        if error is not None and way not in self._failures:
            self._failures.add(way)
            self.log.warning("vehicle link %s failing: %s (retrying quietly)", way, error)
        elif error is None and way in self._failures:
            self._failures.discard(way)
            self.log.info("vehicle link %s works again", way)

    def _heartbeat(self) -> None:
        while True:  # at once, then every period: over udpout the vehicle learns us from it
            try:
                self.send(
                    "heartbeat",
                    mavlink.MAV_TYPE_GCS,
                    mavlink.MAV_AUTOPILOT_INVALID,
                    0,
                    0,
                    mavlink.MAV_STATE_ACTIVE,
                )
            except LinkError:
                pass  # `send` logged it; the next beat tries again
            if self._stop.wait(GCS_HEARTBEAT_S):
                return

    def command(
        self, command: int, *params: float, timeout_s: float = ACK_TIMEOUT_S, tries: int = ACK_TRIES
    ) -> int:
        """Sends COMMAND_LONG `command` and returns its ACK result; raises on no ACK or a refusal.

        Raises:
            CommandFailed: The ACK's result is not ACCEPTED (with the STATUSTEXT since).
            LinkError: No ACK after `tries` sends.
        """
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        name = (
            mavlink.enums["MAV_CMD"][command].name
            if command in mavlink.enums["MAV_CMD"]
            else command
        )
        sent_at = time.monotonic()
        for confirmation in range(tries):
            with self._cond:
                self._acks.pop(command, None)
            self.send(
                "command_long",
                self.state.system_id,
                self.state.component_id,
                command,
                confirmation,
                *p,
            )
            deadline = time.monotonic() + timeout_s
            with self._cond:
                while command not in self._acks and time.monotonic() < deadline:
                    self._cond.wait(deadline - time.monotonic())
                ack = self._acks.get(command)
            if ack is None:
                continue
            result = ack[1]
            if result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS):
                return result
            texts = self.texts_since(sent_at)
            raise CommandFailed(
                f"{name} refused: {ACK_NAMES.get(result, result)}"
                + (f" ({'; '.join(texts)})" if texts else ""),
                result,
                texts,
            )
        raise LinkError(f"{name}: no COMMAND_ACK after {tries} tries of {timeout_s:g} s")

    def texts_since(self, t: float) -> list[str]:
        """STATUSTEXT lines received after monotonic time `t`."""
        return [text for at, _, text in list(self.texts) if at >= t]

    def request_interval(self, message_id: int, rate_hz: float) -> None:
        """Asks for `message_id` at `rate_hz` with MAV_CMD_SET_MESSAGE_INTERVAL."""
        self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6 / rate_hz)

    # --- receiving -------------------------------------------------------------------------

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError, AttributeError) as e:
                if not self._stop.is_set():
                    self._failing("read", e)
                    time.sleep(0.1)
                continue
            self._failing("read", None)
            if msg is not None:
                self._on_message(msg)

    def _on_message(self, msg: object) -> None:
        kind = msg.get_type()  # type: ignore[attr-defined]
        if kind == "BAD_DATA":
            return
        self.received[kind] += 1
        now = time.monotonic()
        s = self.state
        if kind == "HEARTBEAT":
            if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:  # type: ignore[attr-defined]
                return  # another ground station, not the vehicle
            first = s.heartbeat_at == 0.0
            armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)  # type: ignore[attr-defined]
            mode = mavutil.mode_string_v10(msg)
            if first:
                s.system_id, s.component_id = msg.get_srcSystem(), msg.get_srcComponent()  # type: ignore[attr-defined]
                self.log.info(
                    "vehicle %d/%d: autopilot %d, type %d, mode %s, %s",
                    s.system_id,
                    s.component_id,
                    msg.autopilot,  # type: ignore[attr-defined]
                    msg.type,  # type: ignore[attr-defined]
                    mode,
                    "armed" if armed else "disarmed",
                )
            elif mode != s.mode or armed != s.armed:
                self.log.info("vehicle now %s, %s", mode, "armed" if armed else "disarmed")
            s.autopilot, s.mav_type = msg.autopilot, msg.type  # type: ignore[attr-defined]
            s.armed, s.mode, s.system_status = armed, mode, msg.system_status  # type: ignore[attr-defined]
            s.heartbeat_at = now
        elif kind == "LOCAL_POSITION_NED":
            s.position = ned_to_enu(np.array([msg.x, msg.y, msg.z]))  # type: ignore[attr-defined]
            s.velocity = ned_to_enu(np.array([msg.vx, msg.vy, msg.vz]))  # type: ignore[attr-defined]
            s.position_at = now
        elif kind == "ATTITUDE":
            s.attitude = euler_to_quaternion(msg.roll, msg.pitch, msg.yaw)  # type: ignore[attr-defined]
        elif kind == "EKF_STATUS_REPORT":
            s.ekf_flags, s.ekf_at = int(msg.flags), now  # type: ignore[attr-defined]
        elif kind == "EXTENDED_SYS_STATE":
            s.landed_state = int(msg.landed_state)  # type: ignore[attr-defined]
        elif kind == "SYS_STATUS":
            s.battery_remaining = int(msg.battery_remaining)  # type: ignore[attr-defined]
        elif kind == "STATUSTEXT":
            text = str(msg.text).rstrip("\x00")  # type: ignore[attr-defined]
            self.texts.append((now, int(msg.severity), text))  # type: ignore[attr-defined]
            self.log.info("vehicle says: %s", text)
        elif kind == "COMMAND_ACK":
            with self._cond:
                self._acks[int(msg.command)] = (now, int(msg.result))  # type: ignore[attr-defined]
                self._cond.notify_all()

    def heartbeat_age(self) -> float:
        """Seconds since the vehicle's last heartbeat (inf before the first)."""
        at = self.state.heartbeat_at
        return math.inf if at == 0.0 else time.monotonic() - at

    def wait_heartbeat(self, timeout_s: float) -> None:
        """Blocks until the vehicle's first heartbeat; raises `LinkError` naming the address."""
        deadline = time.monotonic() + timeout_s
        while self.state.heartbeat_at == 0.0:
            if time.monotonic() > deadline:
                raise LinkError(f"no vehicle heartbeat on {self.address} within {timeout_s:g} s")
            time.sleep(0.02)

    def close(self) -> None:
        """Stops the threads and closes the connection; idempotent."""
        if self._stop.is_set():
            return
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        try:
            self.conn.close()
        except (OSError, AttributeError):  # pymavlink after a failed TCP reconnect: no socket
            pass
        self.log.info("vehicle link closed")

"""Real autopilots in software (SITL) for the MAVLink tests: ArduCopter and PX4 SIH.

Each autopilot comes from an environment variable (`BECCA_ARDUCOPTER`: the `arducopter`
binary; `BECCA_PX4_SIH`: the `px4-sitl-sih` folder) or else from `../shared/sitl/` beside the
checkout; `sitl_binary` skips the test with the variable's name when neither exists (fails
it instead under `BECCA_SITL_REQUIRED`, as in CI). Every
test starts its own autopilot in a fresh temporary directory with an instance number no other
test (or other pytest process on the machine) holds: each process starts its search at a place
set by its pid and xdist worker, a number whose ports are taken is passed over, and the number
is held with a lock file until the autopilot stops. `Observer` is a second
MAVLink link to the vehicle (ArduCopter's SERIAL1), never a ground station, so it shows what
the autopilot itself reports without taking part in its GCS failsafe.
"""

from __future__ import annotations

import collections
import itertools
import os
import shutil
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sim_procs import ROOT, Proc

from launch.placement import take_lock
from mavlink.frames import ned_to_enu
from mavlink.mav import mavlink, mavutil
from mavlink.vehicle import Vehicle, VehicleConfig
from world_procs.vehicle.mavlink3d import grid_fence

SHARED_SITL = ROOT.parent / "shared" / "sitl"
"""Where CI and this machine keep the autopilots (`../shared/sitl` of the checkout)."""
ARDUCOPTER_ENV = "BECCA_ARDUCOPTER"
PX4_ENV = "BECCA_PX4_SIH"
REQUIRED_ENV = "BECCA_SITL_REQUIRED"
"""Set (as .ci/run does) to fail rather than skip when an autopilot is missing."""
ARDUCOPTER_SPEEDUP = 10
"""Simulated seconds per wall second: the estimator is ready about 3 s after start. The
link's timers are wall-clock and still fit: ArduPilot's telemetry (asked in simulated Hz)
comes 10 times as often, and its GCS failsafe (off in copter.parm) sees our 1 Hz heartbeat
as one every 10 simulated seconds, which the GCS failsafe test allows for."""
ARDUCOPTER_BASE_PORT = 5760
"""SERIAL0 of instance 0; instance N shifts every port by 10 N."""
PX4_OFFBOARD_PORT = 14540
"""PX4 instance N sends its offboard link to 127.0.0.1:(14540 + N)."""
PX4_LOCAL_PORT = 14580
"""PX4 instance N receives its offboard link on (14580 + N)."""
PX4_INSTANCES = range(1, 10)
"""PX4 instances above 9 all send their offboard link to 14549 (its px4-rc.mavlink), so only
1 to 9 have a port of their own (0 is left to people's own runs)."""
PX4_NICE = -10
"""PX4's scheduling priority. It runs in real time only, and when it is starved its simulated
sensors time out: in CI, with three other flights and the rest of the suite beside it, a PX4
armed, reported `MAG #0 failed: TIMEOUT`, then no valid barometer or compass data, and its
failsafe landed it before it reached 1 m. It needs about 15 % of a core, so running it ahead of
the test's other processes costs them little. A negative niceness needs root (CI runs as root);
elsewhere `nice` says so and runs it at the usual priority."""
ARDUCOPTER_INSTANCES = range(10, 60)
"""ArduCopter instances (TCP 5860 to 6353), clear of the usual 0."""
STOP_S = 10.0
"""Wait after SIGTERM before SIGKILL."""
LOCK_DIR = Path("/tmp")
"""Where the instance numbers' lock files are: one place for every test process of the machine."""

_counter = itertools.count()


def sitl_binary(env: str, name: str) -> Path:
    """The autopilot from `env`, else `../shared/sitl/NAME`; skips the test if neither exists."""
    given = os.environ.get(env)
    path = Path(given) if given else SHARED_SITL / name
    if not path.exists():
        why = f"no {name} SITL: set {env} to it, or put it at {SHARED_SITL / name}" + (
            f" ({env}={given} does not exist)" if given else ""
        )
        if os.environ.get(REQUIRED_ENV):  # CI: a missing autopilot is a failure, not a skip
            pytest.fail(why)
        pytest.skip(why)
    return path


def _free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("0.0.0.0" if kind == socket.SOCK_DGRAM else "127.0.0.1", port))
        except OSError:
            return False
    return True


def instance_number(
    ports: Callable[[int], list[tuple[int, int]]], candidates: range, autopilot: str
) -> tuple[int, int]:
    """An instance number whose ports are all free, each process starting at its own place.

    Free ports alone do not reserve a number: two workers once chose PX4 instance 2 within the
    same second, before either PX4 had bound its ports, and the second said "PX4 server already
    running for instance 2". So each number is also taken with an exclusive lock on a file of
    its own, held until the autopilot stops (the kernel drops it with a killed test process).

    Args:
        ports: The (port, socket kind) pairs instance N opens.
        candidates: The numbers to hand out.
        autopilot: Names its lock files (`/tmp/becca-sitl-AUTOPILOT-N.lock`).

    Returns:
        The number and its lock's descriptor: close it once the autopilot has stopped.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    start = os.getpid() * 7 + int(worker or 0) * 3 + next(_counter)
    for k in range(len(candidates)):
        n = candidates[(start + k) % len(candidates)]
        lock = take_lock(LOCK_DIR / f"becca-sitl-{autopilot}-{n}.lock")
        if lock is None:
            continue
        if all(_free(p, kind) for p, kind in ports(n)):
            return n, lock
        os.close(lock)
    raise RuntimeError(f"no SITL instance number in {candidates} has its ports free")


class SitlProcess(Proc):
    """An autopilot process, stopped by its pid: SIGTERM, then SIGKILL."""

    lock: int | None
    """The lock's descriptor on its instance number (`instance_number`), given up once it has
    stopped (None after: `stop` may be called again, and a descriptor closed twice could close
    another file's)."""

    def stop(self) -> int:
        """Stops it, gives up its instance number, and returns its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()
        finally:
            if self.lock is not None:
                os.close(self.lock)
                self.lock = None


class ArduCopter(SitlProcess):
    """ArduCopter SITL (the `+` model) in `workdir`, as instance `n`, at `ARDUCOPTER_SPEEDUP`."""

    name = "arducopter"
    wait_s = 30.0

    def __init__(self, binary: Path, workdir: Path, *params: tuple[str, float]) -> None:
        """Starts it; `params` are written to a second defaults file (e.g. FS_GCS_ENABLE)."""
        self.n, self.lock = instance_number(
            lambda n: [(ARDUCOPTER_BASE_PORT + 10 * n + k, socket.SOCK_STREAM) for k in (0, 2, 3)],
            ARDUCOPTER_INSTANCES,
            self.name,
        )
        self.serial0 = f"tcp:127.0.0.1:{ARDUCOPTER_BASE_PORT + 10 * self.n}"
        self.serial1 = f"tcp:127.0.0.1:{ARDUCOPTER_BASE_PORT + 10 * self.n + 2}"
        defaults = [str(binary.parent / "copter.parm")]
        if params:
            extra = workdir / "test.parm"
            extra.write_text("".join(f"{k} {v}\n" for k, v in params))
            defaults.append(str(extra))
        argv = [str(binary), "--model", "+", "--speedup", str(ARDUCOPTER_SPEEDUP),
                "--defaults", ",".join(defaults), f"-I{self.n}"]  # fmt: skip
        super().__init__(argv, cwd=workdir)
        self.wait_for("Waiting for connection")


class Px4Sih(SitlProcess):
    """PX4 with its SIH quadrotor, instance `n`, in `workdir`; its offboard link is `address`."""

    name = "px4"
    wait_s = 30.0

    def __init__(self, folder: Path, workdir: Path) -> None:
        """Starts it from a private copy of the folder's module links, then waits for it."""
        self.n, self.lock = instance_number(
            lambda n: [
                (PX4_OFFBOARD_PORT + n, socket.SOCK_DGRAM),
                (PX4_LOCAL_PORT + n, socket.SOCK_DGRAM),
            ],  # fmt: skip
            PX4_INSTANCES,
            self.name,
        )
        self.address = f"udpin:0.0.0.0:{PX4_OFFBOARD_PORT + self.n}"
        tree = _px4_tree(folder, workdir / "px4")
        # Given to sh rather than exec'd: the script was just written, and a process another
        # thread forks meanwhile holds it open for writing until its own exec, so exec'ing it
        # can fail with "Text file busy" (it did once, with flights in parallel lanes).
        argv = ["nice", "-n", str(PX4_NICE), "/bin/sh", str(tree / "run.sh"),
                str(workdir / "state"), str(self.n)]  # fmt: skip
        super().__init__(argv, cwd=workdir)
        self.wait_for("Ready for takeoff")


def _px4_tree(folder: Path, into: Path) -> Path:
    """A tree whose `bin/px4-*` module commands are symlinks to `px4`.

    PX4's build makes each `px4-<module>` a symlink to `px4`; a copy that lost its symlinks
    holds them as plain files whose text is the link's target ("px4"), and the start-up script
    then cannot run them. The links are made again here; everything else is linked as it is.
    """
    (into / "bin").mkdir(parents=True)
    for item in folder.iterdir():
        if item.name != "bin":
            (into / item.name).symlink_to(item)
    for item in (folder / "bin").iterdir():
        target = into / "bin" / item.name
        if item.name.startswith("px4-") and item.stat().st_size < 16 and item.read_text() == "px4":
            target.symlink_to("px4")
        else:
            target.symlink_to(item)
    run = into / "run.sh"
    run.unlink()
    shutil.copy(folder / "run.sh", run)  # it finds bin/ and etc/ beside itself
    return into


@dataclass
class Report:
    """One message as the observer saw it: wall time (monotonic) and its fields."""

    at: float
    msg: Any


class Observer:
    """A MAVLink link to the vehicle that records what the autopilot reports.

    On its own link (ArduCopter's SERIAL1) it never sends a heartbeat and uses a system id that
    is not the ground station's (SYSID_MYGCS, 255), so the autopilot's GCS failsafe does not
    count it. `Observer.on(conn)` records from the link a `Vehicle` holds instead (PX4's offboard
    link is its only private one), by pymavlink's message hook.
    """

    SYSTEM = 250

    def __init__(self, address: str | None, rates_hz: dict[int, float], conn: Any = None) -> None:
        """Connects to `address`, asks for each message id at its rate (simulated Hz), records."""
        self.seen: collections.defaultdict[str, list[Report]] = collections.defaultdict(list)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if conn is not None:
            self.conn, self._owned = conn, False
            conn.message_hooks.append(lambda _conn, msg: self._record(msg))
            return
        self.conn, self._owned = (
            mavutil.mavlink_connection(address, source_system=self.SYSTEM),
            True,
        )
        beat = self.conn.wait_heartbeat(timeout=30)
        if beat is None:
            raise AssertionError(f"no heartbeat on the second link {address}")
        self._record(beat)  # so `seen` is never empty of heartbeats once connected
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        for message_id, hz in rates_hz.items():
            self.conn.mav.command_long_send(
                self.conn.target_system, self.conn.target_component,
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, message_id, 1e6 / hz, 0, 0, 0, 0, 0,
            )  # fmt: skip

    @classmethod
    def on(cls, conn: Any) -> Observer:
        """Records every message `conn` (a pymavlink connection in use) receives."""
        return cls(None, {}, conn)

    def _record(self, msg: Any) -> None:
        if msg.get_type() != "BAD_DATA" and msg.get_srcComponent() == 1:  # the autopilot's
            self.seen[msg.get_type()].append(Report(time.monotonic(), msg))

    def _read(self) -> None:
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is not None and msg.get_srcSystem() == self.conn.target_system:
                self._record(msg)

    def set_param(self, name: str, value: float) -> None:
        """Sets an autopilot parameter over this link and waits until it reads back."""
        self.conn.mav.param_set_send(
            self.conn.target_system, self.conn.target_component, name.encode(), value,
            mavlink.MAV_PARAM_TYPE_REAL32,
        )  # fmt: skip
        self.wait(
            lambda: any(
                r.msg.param_id == name and abs(r.msg.param_value - value) < 1e-6
                for r in self.seen["PARAM_VALUE"]
            ),
            f"{name} = {value}",
        )

    def mode(self) -> str:
        """The vehicle's mode in its last heartbeat."""
        beats = self.seen["HEARTBEAT"]
        return mavutil.mode_string_v10(beats[-1].msg) if beats else "UNKNOWN"

    def first(self, kind: str, test: Callable[[Any], bool], after: float = 0.0) -> float:
        """Time of the first `kind` message after `after` for which `test` holds (inf: none)."""
        return next(
            (r.at for r in list(self.seen[kind]) if r.at > after and test(r.msg)), float("inf")
        )

    def wait(self, done: Callable[[], bool], what: str, timeout_s: float = 60.0) -> float:
        """Waits for `done()`; returns the time it held; fails the test naming `what`."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > deadline:
                raise AssertionError(f"the vehicle never showed {what} within {timeout_s:g} s")
            time.sleep(0.02)
        return time.monotonic()

    def close(self) -> None:
        """Stops recording and closes its own link."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self._owned:
            self.conn.close()


# --- judging a flight on the autopilot's own reports -----------------------------------------


def config(address: str, **overrides: float) -> VehicleConfig:
    """The vehicle link as mavlink3d sets it up, with quick failsafes."""
    low, high = grid_fence()
    return VehicleConfig(
        address=address, geofence_low=low, geofence_high=high,
        **({"agent_timeout_s": 1.0, "land_after_s": 2.0, "link_timeout_s": 1.0} | overrides),
    )  # fmt: skip


def target_of(msg: Any) -> np.ndarray:
    """The autopilot's position target, ENU."""
    return ned_to_enu(np.array([msg.x, msg.y, msg.z]))


def target_changes(obs: Observer, after: float, before: float = float("inf")) -> list[float]:
    """Times at which the autopilot's target moved (one per setpoint while it walks)."""
    reports = [r for r in list(obs.seen["POSITION_TARGET_LOCAL_NED"]) if after < r.at < before]
    return [
        b.at
        for a, b in zip(reports, reports[1:], strict=False)
        if np.linalg.norm(target_of(a.msg) - target_of(b.msg)) > 1e-4
    ]


def position(obs: Observer) -> np.ndarray:
    """The vehicle's last reported position, ENU."""
    m = obs.seen["LOCAL_POSITION_NED"][-1].msg
    return ned_to_enu(np.array([m.x, m.y, m.z]))


def wait_at(obs: Observer, p: np.ndarray, what: str, within_m: float = 0.25) -> float:
    """Waits until the vehicle reports itself within `within_m` of `p`."""
    return obs.wait(lambda: np.linalg.norm(position(obs) - p) < within_m, what, 30)


def wait_mode(obs: Observer, mode: str, after: float) -> float:
    """When the autopilot's heartbeat first showed `mode` after `after`."""
    obs.wait(lambda: obs.mode() == mode, f"mode {mode}", 30)
    return obs.first("HEARTBEAT", lambda m: mavutil.mode_string_v10(m) == mode, after)


def wait_disarmed(obs: Observer) -> None:
    """Waits until the autopilot's heartbeat shows it disarmed."""
    obs.wait(
        lambda: not obs.seen["HEARTBEAT"][-1].msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
        "disarmed after landing",
        60,
    )


def hold_and_land(
    obs: Observer, silence_at: float, vehicle: Vehicle, land: str = "LAND"
) -> tuple[float, float]:
    """(silence to hold, hold to LAND) seen in the autopilot's target and heartbeat."""
    landed = wait_mode(obs, land, silence_at)
    changes = target_changes(obs, silence_at, landed)
    hold = changes[-1] if changes else silence_at
    assert vehicle.failsafe.state.value == "land"
    return hold - silence_at, landed - hold

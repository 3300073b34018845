"""Real autopilots in software (SITL) for the bridge tests: ArduCopter and PX4 SIH.

Each autopilot comes from an environment variable (`BECCA_ARDUCOPTER`: the `arducopter`
binary; `BECCA_PX4_SIH`: the `px4-sitl-sih` folder) or else from `../shared/sitl/` beside the
checkout; `sitl_binary` skips the test with the variable's name when neither exists. Every
test starts its own autopilot in a fresh temporary directory with an instance number no other
test (or other pytest process on the machine) holds: numbers are drawn per process from its
pid and xdist worker, and one whose ports are taken is passed over. `Observer` is a second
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

import pytest
from sim_procs import ROOT, Proc

from bridge.mav import mavlink, mavutil

SHARED_SITL = ROOT.parent / "shared" / "sitl"
"""Where CI and this machine keep the autopilots (`../shared/sitl` of the checkout)."""
ARDUCOPTER_ENV = "BECCA_ARDUCOPTER"
PX4_ENV = "BECCA_PX4_SIH"
ARDUCOPTER_SPEEDUP = 10
"""Simulated seconds per wall second. Our GCS heartbeat (1 Hz wall) and telemetry requests
are in wall and simulated time respectively, so a higher speed-up would starve the bridge of
position reports (20 Hz simulated) and trip ArduPilot's GCS timeout (5 s simulated)."""
ARDUCOPTER_BASE_PORT = 5760
"""SERIAL0 of instance 0; instance N shifts every port by 10 N."""
PX4_OFFBOARD_PORT = 14540
"""PX4 instance N sends its offboard link to 127.0.0.1:(14540 + N)."""
PX4_FIRST_INSTANCE = 11
"""PX4 instances start above 10: 14540 + 10 is the GCS port every PX4 instance sends to."""
INSTANCES_PER_PROCESS = 8
"""Instance numbers one pytest process may hold over its run (a block per process)."""
BLOCKS = 8
"""Blocks of instance numbers (ArduCopter's ports reach 5760 + 10 * 64 + 3)."""
STOP_S = 10.0
"""Wait after SIGTERM before SIGKILL."""

_counter = itertools.count()


def sitl_binary(env: str, name: str) -> Path:
    """The autopilot from `env`, else `../shared/sitl/NAME`; skips the test if neither exists."""
    given = os.environ.get(env)
    path = Path(given) if given else SHARED_SITL / name
    if not path.exists():
        pytest.skip(
            f"no {name} SITL: set {env} to it, or put it at {SHARED_SITL / name}"
            + (f" ({env}={given} does not exist)" if given else "")
        )
    return path


def _free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("0.0.0.0" if kind == socket.SOCK_DGRAM else "127.0.0.1", port))
        except OSError:
            return False
    return True


def instance_number(ports: Callable[[int], list[tuple[int, int]]], first: int = 0) -> int:
    """An instance number whose ports are all free, from this process's own block.

    Args:
        ports: The (port, socket kind) pairs instance N opens.
        first: The lowest number to hand out.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    block = (os.getpid() + int(worker or 0)) % BLOCKS
    for _ in range(INSTANCES_PER_PROCESS * BLOCKS):
        n = first + block * INSTANCES_PER_PROCESS + next(_counter) % INSTANCES_PER_PROCESS
        if all(_free(p, kind) for p, kind in ports(n)):
            return n
        block = (block + 1) % BLOCKS
    raise RuntimeError("no SITL instance number with free ports")


class SitlProcess(Proc):
    """An autopilot process, stopped by its pid: SIGTERM, then SIGKILL."""

    def stop(self) -> int:
        """Stops it and returns its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


class ArduCopter(SitlProcess):
    """ArduCopter SITL (the `+` model) in `workdir`, as instance `n`, at `ARDUCOPTER_SPEEDUP`."""

    name = "arducopter"
    wait_s = 30.0

    def __init__(self, binary: Path, workdir: Path, *params: tuple[str, float]) -> None:
        """Starts it; `params` are written to a second defaults file (e.g. FS_GCS_ENABLE)."""
        self.n = instance_number(
            lambda n: [(ARDUCOPTER_BASE_PORT + 10 * n + k, socket.SOCK_STREAM) for k in (0, 2, 3)]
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
        self.n = instance_number(
            lambda n: [
                (PX4_OFFBOARD_PORT + n, socket.SOCK_DGRAM),
                (PX4_OFFBOARD_PORT + 40 + n, socket.SOCK_DGRAM),
            ],  # fmt: skip
            PX4_FIRST_INSTANCE,
        )
        self.address = f"udpin:0.0.0.0:{PX4_OFFBOARD_PORT + self.n}"
        tree = _px4_tree(folder, workdir / "px4")
        super().__init__([str(tree / "run.sh"), str(workdir / "state"), str(self.n)], cwd=workdir)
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
    """A second MAVLink link to the vehicle that records what the autopilot reports.

    It never sends a heartbeat and uses a system id that is not the ground station's
    (SYSID_MYGCS, 255), so the autopilot's GCS failsafe does not count it.
    """

    SYSTEM = 250

    def __init__(self, address: str, rates_hz: dict[int, float]) -> None:
        """Connects, asks for each message id at its rate (simulated Hz), and starts recording."""
        self.conn = mavutil.mavlink_connection(address, source_system=self.SYSTEM)
        if self.conn.wait_heartbeat(timeout=30) is None:
            raise AssertionError(f"no heartbeat on the second link {address}")
        self.seen: collections.defaultdict[str, list[Report]] = collections.defaultdict(list)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        for message_id, hz in rates_hz.items():
            self.conn.mav.command_long_send(
                self.conn.target_system, self.conn.target_component,
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, message_id, 1e6 / hz, 0, 0, 0, 0, 0,
            )  # fmt: skip

    def _read(self) -> None:
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is not None and msg.get_srcSystem() == self.conn.target_system:
                self.seen[msg.get_type()].append(Report(time.monotonic(), msg))

    def set_param(self, name: str, value: float) -> None:
        """Sets an autopilot parameter over this link and waits until it reads back."""
        self.conn.mav.param_set_send(
            self.conn.target_system, self.conn.target_component, name.encode(), value,
            mavlink.MAV_PARAM_TYPE_REAL32,
        )  # fmt: skip
        self.wait(
            lambda: any(
                r.msg.param_id == name and abs(r.msg.param_value - value) < 1e-6  # type: ignore[attr-defined]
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
        """Stops recording and closes the link."""
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()

"""Helpers that run `becca` as a subprocess and watch what it starts."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
"""The repository root: subprocesses run here so `python -m <module>` finds the packages."""
_CONSOLE_SCRIPT = Path(sys.executable).with_name("becca")
BECCA: list[str] = (
    [str(_CONSOLE_SCRIPT)]
    if _CONSOLE_SCRIPT.is_file()
    else [sys.executable, "-c", "from launch.cli import main; main()"]
)
"""How to invoke the `becca` console script (the one `[project.scripts]` installs in the venv)."""
READY = re.compile(r"ready on becca/(?P<run>[^/]+)/@alive/(?P<name>\w+) \(pid (?P<pid>\d+)\)")
"""The log line every process writes once it is on the bus."""
ROLES = ("world", "preprocess", "reward", "agent")
PROCESS_MODULES = dict(
    zip(
        ROLES,
        (
            "world_procs.nodes.world",
            "world_procs.nodes.preprocess",
            "world_procs.nodes.reward",
            "agent_proc.node",
        ),
        strict=True,
    )
)
"""Role → module of the four processes of a lockstep run."""


def becca_ok(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """Runs `becca ARGS` (with `env` added to the environment) and fails unless it exits 0."""
    r = subprocess.run(
        [*BECCA, *args], cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=60, env={**os.environ, **(env or {})},
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return r


def status_rows(*args: str) -> list[dict]:
    """`becca status --json` rows: one per live process."""
    return json.loads(becca_ok("status", "--wait", "1.0", "--json", *args).stdout)["processes"]


def rejected_by(launch_file: str, name: str) -> int:
    """How many messages process `name` of the launch file's run has rejected so far."""
    return {r["process"]: r["rejected"] for r in status_rows("--launch", launch_file)}[name]


def flood(settings: Any, key: str, seconds: float = 1.0, settle_s: float = 1.0) -> None:
    """Opens a Zenoh session with `settings` (a ZenohSettings) and puts garbage on `key`.

    `settle_s` first lets routes form, so a put that never arrives was denied, not early.
    """
    import zenoh

    from runtime.zenoh_config import build_config

    with zenoh.open(build_config(settings)) as session:
        time.sleep(settle_s)
        pub = session.declare_publisher(key)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            pub.put(b"\x00not a message")
            time.sleep(0.02)


def pid_running(pid: int, module: str | None = None) -> bool:
    """True if `pid` is a live (not zombie) process, and, when given, one running `module`."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        cmdline = (
            Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        )
    except (FileNotFoundError, ProcessLookupError):
        return False
    state = stat.rsplit(")", 1)[1].split()[0]
    if state in ("Z", "X"):
        return False
    return module is None or module in cmdline


def wait_gone(pids: dict[int, str], timeout_s: float = 10.0) -> list[int]:
    """Waits until none of `pids` (pid → module) is running; returns those still running."""
    deadline = time.monotonic() + timeout_s
    while True:
        left = [p for p, m in pids.items() if pid_running(p, m)]
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.05)


class BeccaProcess:
    """A `becca` subprocess whose stderr is read line by line as it comes."""

    def __init__(
        self, args: list[str], env: dict[str, str] | None = None, prefix: Sequence[str] = ()
    ) -> None:
        """Starts `becca ARGS`, behind the command `prefix` if one is given (`netns_exec`)."""
        self.args = args
        self.proc = subprocess.Popen(
            [*prefix, *BECCA, *args],
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
        )
        self.stderr_lines: list[str] = []
        self.children: dict[str, int] = {}
        """Process name → pid, from the children's `ready on ...` lines."""
        self._cond = threading.Condition()
        self._stdout = b""
        self._readers = [
            threading.Thread(target=self._read_stderr, daemon=True),
            threading.Thread(target=self._read_stdout, daemon=True),
        ]
        for t in self._readers:
            t.start()

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None
        for raw in self.proc.stderr:
            line = raw.decode(errors="replace").rstrip("\n")
            with self._cond:
                self.stderr_lines.append(line)
                m = READY.search(line)
                if m:
                    self.children[m["name"]] = int(m["pid"])
                self._cond.notify_all()

    def _read_stdout(self) -> None:
        assert self.proc.stdout is not None
        self._stdout = self.proc.stdout.read()

    @property
    def stderr(self) -> str:
        with self._cond:
            return "\n".join(self.stderr_lines)

    def wait_for_line(self, pattern: str, timeout_s: float = 30.0) -> str:
        """Waits for a stderr line matching `pattern`; fails the test with the log if none comes."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        seen = 0
        with self._cond:
            while True:
                for line in self.stderr_lines[seen:]:
                    if rx.search(line):
                        return line
                seen = len(self.stderr_lines)
                left = deadline - time.monotonic()
                if left <= 0 or (
                    self.proc.poll() is not None
                    and not any(t.is_alive() for t in self._readers[:1])
                ):
                    pytest.fail(
                        f"no stderr line matching {pattern!r} (exit {self.proc.poll()}); stderr:\n{self.stderr}"
                    )
                self._cond.wait(min(left, 0.2))

    def wait(self, timeout_s: float = 60.0) -> int:
        """Waits for exit; returns the exit code (fails the test on timeout)."""
        try:
            code = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(
                f"becca {' '.join(self.args)} still running after {timeout_s:g} s; stderr:\n{self.stderr}"
            )
        for t in self._readers:
            t.join(5)
        return code

    @property
    def stdout(self) -> str:
        return self._stdout.decode(errors="replace")

    def summary(self) -> dict:
        """The JSON summary on the last line of stdout."""
        lines = self.stdout.strip().splitlines()
        assert lines, f"no stdout; stderr:\n{self.stderr}"
        return json.loads(lines[-1])

    def child_modules(self) -> dict[int, str]:
        """pid → module of every child seen so far."""
        with self._cond:
            return {pid: PROCESS_MODULES.get(name, "") for name, pid in self.children.items()}

    def cleanup(self) -> None:
        """Kills what is left of this run: the supervisor and the children it reported."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        for pid, module in self.child_modules().items():
            if pid_running(pid, module):
                os.kill(pid, signal.SIGKILL)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()


SPLIT_ROLES = """
[process.world]
machine = "B"
[process.preprocess]
machine = "B"
[process.reward]
machine = "A"
[process.agent]
machine = "A"
agent = "random"
"""
"""Launch-file tables of a run split like a robot and a workstation: the world side on machine B,
the reward and agent on A (the supervisor's machine)."""


def start_routed(
    path: str,
    router_args: list[str],
    listening: str,
    becca: Any = BeccaProcess,
    copies: Mapping[str, str] | None = None,
) -> list[BeccaProcess]:
    """`becca router ROUTER_ARGS`, then the launch file's machines B and A (A supervises).

    Returns [router, A, B]; `listening` is the router's log line to wait for before the machines.
    `copies`: machine → its own copy of the launch file, in a folder with only its own secrets
    (default: every machine runs `path`).
    """
    own = copies or {}
    r = becca(["router", *router_args])
    r.wait_for_line(listening, 30)
    b = becca(["launch", own.get("B", path), "--machine", "B"])
    a = becca(["launch", own.get("A", path), "--machine", "A", "--json", "--no-progress"])
    return [r, a, b]


def assert_routed_run_completes(procs: list[BeccaProcess], steps: int) -> None:
    """Machines A and B of `start_routed` end cleanly and A's summary has every reward."""
    _, a, b = procs
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    assert a.summary()["rewards_received"] == steps


@contextlib.contextmanager
def long_routed_run(
    path: str, router_args: list[str], listening: str, copies: Mapping[str, str] | None = None
) -> Iterator[list[BeccaProcess]]:
    """A run of `start_routed` that has taken its first step; on exit Ctrl-C to A stops it all.

    A exits 130 (interrupted), B 1 (its run failed), and no child process is left.
    """
    procs = start_routed(path, router_args, listening, copies=copies)
    _, a, b = procs
    try:
        a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
        yield procs
        children = {**a.child_modules(), **b.child_modules()}
        a.proc.send_signal(signal.SIGINT)
        assert a.wait(30) == 130, a.stderr
        assert b.wait(30) == 1, b.stderr
        assert not wait_gone(children, 15)
    finally:
        for p in procs:
            p.cleanup()


def netns_exec(namespace: str) -> list[str]:
    """The command prefix that runs a command inside network namespace `namespace`."""
    return ["ip", "netns", "exec", namespace]


def launch_in_netns(
    becca: Any, path: str, namespaces: Mapping[str, tuple[str, ...]], order: Sequence[str]
) -> dict[str, BeccaProcess]:
    """`becca launch PATH --machine M --json` for each machine M of `order`, in its namespace.

    `namespaces` maps a machine to (namespace, ...), as the netns fixtures give it. The last of
    `order` is the supervisor's machine and starts last, without a progress bar.
    """
    procs = {}
    for m in order:
        extra = ["--no-progress"] if m == order[-1] else []
        args = ["launch", path, "--machine", m, "--json", *extra]
        procs[m] = becca(args, prefix=netns_exec(namespaces[m][0]))
    return procs


def ip(*args: str) -> None:
    """Runs `ip ARGS`; raises RuntimeError with its message if it fails."""
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)
    if r.returncode != 0:
        raise RuntimeError(f"`ip {' '.join(args)}` failed: {r.stderr.strip()}")


def require_netns() -> None:
    """Skips the test, saying why, where network namespaces can't be made (not root, no `ip`)."""
    import shutil

    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (`ip netns add`); CI runs as root")
    if shutil.which("ip") is None:
        pytest.skip("the `ip` command (iproute2) is not installed")


def delete_netns(names: list[str]) -> None:
    """Deletes the namespaces (and with them their veth pairs and bridges)."""
    for n in names:
        subprocess.run(["ip", "netns", "del", n], capture_output=True, timeout=10)

"""Helpers of the MAVLink tests: free loopback ports, the vehicle simulator and other processes."""

from __future__ import annotations

import secrets
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A loopback port nobody listens on right now (TCP or UDP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Proc:
    """A subprocess whose merged output is collected line by line."""

    name = "process"
    """What to call it when a line never comes."""
    wait_s = 60.0
    """How long `wait_for` waits by default."""

    def __init__(self, argv: list[str], cwd: Path = ROOT) -> None:
        self.proc = subprocess.Popen(
            argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())

    def wait_for(self, text: str, timeout_s: float | None = None) -> str:
        """The first line containing `text`; fails the test after `timeout_s` (default `wait_s`),
        or as soon as the process has exited and all its output is read without it."""
        deadline = time.monotonic() + (self.wait_s if timeout_s is None else timeout_s)
        while time.monotonic() < deadline:
            done = self.proc.poll() is not None and not self._reader.is_alive()
            for line in list(self.lines):
                if text in line:
                    return line
            if done:
                break
            time.sleep(0.02)
        raise AssertionError(f"{self.name} never logged {text!r}; log:\n" + self.log())

    def log(self) -> str:
        """Everything it printed so far."""
        return "\n".join(self.lines)

    def finish(self, timeout_s: float = 60.0) -> int:
        """Waits for the exit code; after `timeout_s` kills it and fails with its log."""
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            self._reader.join(5)
            raise AssertionError(
                f"{self.name} still running after {timeout_s:g} s; log:\n{self.log()}"
            ) from None


class SimProcess(Proc):
    """`python -m mavlink.vehicle_sim`, started and listening."""

    name = "vehicle sim"
    wait_s = 30.0

    def __init__(self, transport: str, *args: str) -> None:
        kind = socket.SOCK_DGRAM if transport == "udp" else socket.SOCK_STREAM
        port = free_port(kind)
        self.listen = f"{transport}in:127.0.0.1:{port}"
        self.address = f"udpout:127.0.0.1:{port}" if transport == "udp" else f"tcp:127.0.0.1:{port}"
        super().__init__(
            [sys.executable, "-m", "mavlink.vehicle_sim", "--listen", self.listen, *args]
        )
        self.wait_for("listening on")

    def stop(self) -> int:
        """SIGTERM, then the exit code."""
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            return self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


def checkpoint_server(checkpoint: Path) -> tuple[Proc, str, str]:
    """An agent started from `checkpoint`, alone on a run and endpoint of its own, serving it.

    The sim side of a transfer over the bus, after its run: (process, checkpoint key, endpoint).
    """
    run = f"sim-{secrets.token_hex(3)}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = Proc(
        [sys.executable, "-m", "agent_proc.node", "--run", run,
         "--checkpoint", str(checkpoint), "--zenoh.listen", endpoint,
         "--zenoh.multicast", "False"]
    )  # fmt: skip
    return proc, f"becca/{run}/agent/checkpoint", endpoint

"""Fixtures of the recorder tests: a test bus session, a recorder subprocess, a recorded run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import zenoh

from runtime.zenoh_config import free_port
from schemas.keys import RunKeys
from schemas.messages import Message, encode

ROOT = Path(__file__).resolve().parents[2]
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]
"""`becca` through the interpreter running the tests (no dependence on the console script)."""


@dataclass
class Bus:
    """A Zenoh session of the test that listens on a loopback port the processes connect to."""

    session: zenoh.Session
    port: int

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def args(self) -> list[str]:
        """Flags that connect a child process to this session."""
        return [
            "--zenoh.connect",
            self.endpoint,
            "--zenoh.listen",
            "tcp/127.0.0.1:0",
            "--zenoh.multicast",
            "False",
        ]


@pytest.fixture
def bus() -> Iterator[Bus]:
    port = free_port()
    conf = zenoh.Config()
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf) as session:
        yield Bus(session, port)


@dataclass
class Publisher:
    """Publishes hand-built messages of one sender on one key, with any sequence number."""

    bus: Bus
    key: str
    pub: zenoh.Publisher = field(init=False)

    def __post_init__(self) -> None:
        self.pub = self.bus.session.declare_publisher(
            self.key, congestion_control=zenoh.CongestionControl.BLOCK
        )

    def send(self, msg: Message) -> None:
        self.pub.put(encode(msg))

    def raw(self, data: bytes) -> None:
        self.pub.put(data)


class RecorderProcess:
    """`python -m recorder.node` on the test bus; waits for its liveliness token."""

    def __init__(self, bus: Bus, run: str, out: Path, *extra: str) -> None:
        self.bus = bus
        self.keys = RunKeys(run)
        self.out = out
        alive = threading.Event()

        def on_alive(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                alive.set()

        sub = bus.session.liveliness().declare_subscriber(
            self.keys.alive("recorder"), on_alive, history=True
        )
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "recorder.node",
                "--run",
                run,
                "--out",
                str(out),
                *bus.args(),
                *extra,
            ],
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        deadline = time.monotonic() + 20
        while not alive.wait(0.05):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.kill()
                pytest.fail(f"recorder never came up; stderr:\n{self.stderr()}")
        sub.undeclare()
        time.sleep(0.2)  # the token is up once subscribed; let the routes settle

    def stderr(self) -> str:
        assert self.proc.stderr is not None
        if self.proc.poll() is None:
            return ""
        return self.proc.stderr.read().decode(errors="replace")

    def wait(self, timeout_s: float = 20) -> int:
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"recorder still running after {timeout_s} s")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()


@pytest.fixture
def recorder(bus: Bus) -> Iterator[type[RecorderProcess]]:
    started: list[RecorderProcess] = []

    def start(run: str, out: Path, *extra: str) -> RecorderProcess:
        r = RecorderProcess(bus, run, out, *extra)
        started.append(r)
        return r

    yield start  # type: ignore[misc]
    for r in started:
        r.kill()
        if r.proc.stderr is not None:
            r.proc.stderr.close()


@pytest.fixture(scope="session")
def recorded_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, str]:
    """`becca run --agent random --steps 300 --record X.mcap`: the log, the summary, stderr."""
    out = tmp_path_factory.mktemp("run") / "run.mcap"
    proc = subprocess.run(
        [
            *BECCA,
            "run",
            "--agent",
            "random",
            "--steps",
            "300",
            "--seed",
            "3",
            "--no-progress",
            "--json",
            "--record",
            str(out),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr

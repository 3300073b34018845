"""The Rerun web viewer served from this machine (`becca replay --serve`, `becca run --rerun-serve`).

Rerun's own CLI (`rerun --serve-web`, the binary that rerun-sdk installs) hosts both the gRPC
server that holds the recording and the web viewer's files; we stream into it with
`connect_grpc`. It runs as a child process for as long as the command that started it, so
the recording stays served until the command ends (a server owned by an in-process
`RecordingStream` goes away with that object), and it binds where we say: loopback unless the
user names another interface (the SDK's in-process web server always binds 0.0.0.0). People
open the page through `recorder.rerun_page.PageProxy`, which adds a policy that keeps the
browser from reaching anything but our two servers.

Rerun's analytics are off in every process we start: `rerun_env()` is the environment they get.
"""

from __future__ import annotations

import ctypes
import importlib.util
import logging
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runtime.hosts import is_loopback
from runtime.zenoh_config import free_port
from schemas.errors import BeccaError

from .rerun_page import PageProxy, content_security_policy

__all__ = [
    "DEFAULT_GRPC_PORT",
    "DEFAULT_HOST",
    "DEFAULT_WEB_PORT",
    "ServedViewer",
    "ViewerNotServed",
    "analytics_off",
    "rerun_env",
]

log = logging.getLogger("rerun")

DEFAULT_HOST = "127.0.0.1"
"""Only this machine can open the viewer unless the user names another interface."""
DEFAULT_WEB_PORT = 9090
"""Rerun's own default port for the web viewer's page."""
DEFAULT_GRPC_PORT = 9876
"""Rerun's own default port for the gRPC server that holds the recording."""
START_TIMEOUT_S = 30.0
"""How long the Rerun CLI may take to listen on both ports (it is a 300 MB binary; a loaded
2-core box needs a few seconds to map it)."""
STOP_TIMEOUT_S = 5.0
"""How long the CLI gets to exit after SIGTERM before it is killed."""
ANSI = re.compile(r"\x1b\[[0-9;]*m")
"""The colour codes of Rerun's log lines, left out of our error messages."""
LOCAL_NAMES = ("127.0.0.1", "localhost")
"""How a browser on this machine may name it: both may reach the gRPC server."""
PR_SET_PDEATHSIG = 1
"""prctl option: the signal a child gets when its parent dies."""
ANALYTICS_OPT_IN = "BECCA_RERUN_ANALYTICS"
"""Set to 1 to leave Rerun's analytics as the user configured them (`rerun analytics`)."""


class ViewerNotServed(BeccaError):
    """The Rerun web viewer could not be started."""


def rerun_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a Rerun process we start: analytics off, unless the user opted in.

    Rerun 0.41's native analytics (the viewer, the server that hands out the web viewer) are
    disabled when `CI` is set, unless `FORCE_RERUN_ANALYTICS` forces them; there is no other
    per-process switch (`rerun analytics disable` changes the user's own config file).
    """
    env = dict(os.environ if base is None else base)
    if env.get(ANALYTICS_OPT_IN) == "1":
        return env
    env["CI"] = "1"
    env.pop("FORCE_RERUN_ANALYTICS", None)
    return env


def analytics_off() -> None:
    """Turns Rerun's analytics off in this process and the viewers it spawns (see `rerun_env`)."""
    env = rerun_env()
    for key in ("CI", "FORCE_RERUN_ANALYTICS"):
        if key in env:
            os.environ[key] = env[key]
        else:
            os.environ.pop(key, None)


def rerun_cli() -> Path:
    """The Rerun binary itself (`RERUN_CLI_PATH`, else rerun-sdk's `rerun_cli` package).

    Not the `rerun` console script: that is a Python wrapper whose child outlives a signal
    sent to it.

    Raises:
        ViewerNotServed: there is none.
    """
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return Path(override)
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).with_name("rerun.exe" if sys.platform == "win32" else "rerun")
        if binary.exists():
            return binary
    raise ViewerNotServed(
        "the Rerun CLI is not installed: `uv sync` (or `pip install rerun-sdk==0.41.*`)"
    )


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the parent dies, even by SIGKILL (Linux).

    The signal comes when the thread that started the child ends: start it from the main one.
    """
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _reachable(host: str) -> str:
    """The address this machine reaches a server bound to `host` at."""
    return "127.0.0.1" if host in ("0.0.0.0", "::") else host


def _listening(host: str, port: int) -> bool:
    try:
        with socket.create_connection((_reachable(host), port), timeout=0.5):
            return True
    except OSError:
        return False


@dataclass
class ServedViewer:
    """A running `rerun --serve-web`: its gRPC server and the web viewer's page.

    Use it as a context manager, or call `start()` and `close()`.

    Args:
        host: Interface both servers bind (a browser elsewhere must reach both).
        web_port: Port of the page (0: any free one).
        grpc_port: Port of the gRPC server (0: any free one).
        memory_limit: What the server buffers for viewers that connect late.
    """

    host: str = DEFAULT_HOST
    web_port: int = DEFAULT_WEB_PORT
    grpc_port: int = DEFAULT_GRPC_PORT
    memory_limit: str = "1GiB"
    _proc: subprocess.Popen[bytes] | None = field(default=None, init=False, repr=False)
    _err: Any = field(default=None, init=False, repr=False)
    _page: PageProxy | None = field(default=None, init=False, repr=False)

    @property
    def public_host(self) -> str:
        """The host name a browser uses: this machine's name when bound to every interface."""
        return socket.gethostname() if self.host in ("0.0.0.0", "::") else self.host

    @property
    def grpc_url(self) -> str:
        """Where SDKs send data and the viewer reads it."""
        return f"rerun+http://{self.public_host}:{self.grpc_port}/proxy"

    @property
    def web_url(self) -> str:
        """The page, opened on the served recording."""
        query = urllib.parse.urlencode({"url": self.grpc_url})
        return f"http://{self.public_host}:{self.web_port}/?{query}"

    def info(self) -> dict[str, Any]:
        """What to print for people: the URLs and ports."""
        return {
            "viewer_url": self.web_url,
            "grpc": self.grpc_url,
            "host": self.host,
            "web_port": self.web_port,
        }

    def start(self) -> ServedViewer:
        """Starts the CLI, waits until it listens, then serves the page.

        Raises:
            ViewerNotServed: the CLI exited or did not listen in time (a port in use, say).
        """
        if self._proc is not None:
            return self
        self.web_port = self.web_port or free_port()
        self.grpc_port = self.grpc_port or free_port()
        if not is_loopback(self.host):
            log.warning(
                "serving the Rerun viewer on %s: anyone who reaches this machine can watch the run",
                self.host,
            )
        rerun_web = free_port()  # Rerun's own page server, behind ours
        grpc_origins = {f"http://{h}:{self.grpc_port}" for h in (self.public_host, *LOCAL_NAMES)}
        try:  # bind the page's port first: a taken one fails before anything starts
            self._page = PageProxy(
                self.host,
                self.web_port,
                f"http://{_reachable(self.host)}:{rerun_web}",
                content_security_policy(sorted(grpc_origins)),
            )
        except OSError as e:
            raise ViewerNotServed(
                f"the web viewer's port {self.host}:{self.web_port} is taken ({e}):"
                " pick another with --web-port"
            ) from e
        cmd = [
            str(rerun_cli()),
            "--serve-web",
            "--bind",
            self.host,
            "--port",
            str(self.grpc_port),
            "--web-viewer-port",
            str(rerun_web),
            "--server-memory-limit",
            self.memory_limit,
        ]
        if not is_loopback(self.host):  # the page's origin is no longer localhost
            cmd += ["--cors-allow-origin", f"http://{self.public_host}:{self.web_port}"]
        self._err = tempfile.TemporaryFile()  # a pipe nobody reads would fill and block it
        self._proc = subprocess.Popen(
            cmd,
            env=rerun_env(),
            stdin=subprocess.DEVNULL,
            stdout=self._err,
            stderr=self._err,
            start_new_session=True,  # Ctrl-C in the terminal is ours to handle, not its
            preexec_fn=_die_with_parent,
        )
        deadline = time.monotonic() + START_TIMEOUT_S
        while not (_listening(self.host, self.grpc_port) and _listening(self.host, rerun_web)):
            if self._proc.poll() is not None or time.monotonic() > deadline:
                lines = ANSI.sub("", self._stop()).strip().splitlines()
                err = lines[-1] if lines else f"not listening after {START_TIMEOUT_S:g} s"
                raise ViewerNotServed(
                    f"Rerun's server for {self.host}:{self.grpc_port} did not start: {err}"
                    " (another Rerun viewer on that port? pick another with --grpc-port)"
                )
            time.sleep(0.1)
        self._page.start()
        log.info("Rerun web viewer at %s", self.web_url)
        return self

    def _stop(self) -> str:
        """Stops the page and the CLI (by its pid); returns what the CLI wrote on stderr."""
        if self._page is not None:
            self._page.close()
            self._page = None
        proc, self._proc = self._proc, None
        if proc is None:
            return ""
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if self._err is None:
            return ""
        self._err.seek(0)
        err = self._err.read().decode(errors="replace")
        self._err.close()
        self._err = None
        return err

    def close(self) -> None:
        """Stops serving (idempotent)."""
        self._stop()

    def __enter__(self) -> ServedViewer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

"""Serves the trainer's page from a thread of the reward process, on a socket bound up front.

Binding before the server starts makes a taken port a clear error at startup (not a log line
from a dying thread) and lets `port = 0` pick a free one.
"""

from __future__ import annotations

import logging
import socket
import threading
import time

import uvicorn
from starlette.applications import Starlette

__all__ = ["WebServer"]

log = logging.getLogger("reward")

MESSAGE_MAX_BYTES = 1024
"""Largest WebSocket message accepted: a click is about 20 bytes."""
CONNECTIONS_MAX = 16
"""Open connections served at once (a few trainers' tabs); more get 503, not the process's memory."""
GRACE_S = 1
"""Seconds open pages get at exit before their connections are cut."""
STOP_TIMEOUT_S = 3.0
"""Longest wait for the server thread at exit."""
START_TIMEOUT_S = 10.0
"""Longest wait for the server to serve (it takes about 0.5 s on a busy 2-core machine)."""
START_POLL_S = 0.01


class WebServer:
    """uvicorn serving `app` on `host:port` in a daemon thread; use as a context manager."""

    def __init__(self, app: Starlette, host: str, port: int) -> None:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.sock.bind((host, port))
        except OSError as e:
            self.sock.close()
            raise OSError(f"cannot serve the trainer page on {host}:{port}: {e}") from None
        self.host, self.port = host, int(self.sock.getsockname()[1])
        config = uvicorn.Config(
            app,
            ws_max_size=MESSAGE_MAX_BYTES,
            limit_concurrency=CONNECTIONS_MAX,
            timeout_graceful_shutdown=GRACE_S,
            log_config=None,
            access_log=False,
            lifespan="off",
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, name="trainer-web", daemon=True
        )

    @property
    def url(self) -> str:
        """The page's address."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def __enter__(self) -> WebServer:
        """Starts serving and waits until the page answers, so `ready` means the page is up."""
        self.thread.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                self.__exit__()
                raise OSError(f"the trainer page on {self.url} did not start")
            time.sleep(START_POLL_S)
        log.info("trainer page on %s", self.url)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(STOP_TIMEOUT_S)
        self.sock.close()

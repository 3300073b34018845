"""The web viewer's page, handed out with a Content-Security-Policy that keeps it on this machine.

Rerun's web viewer sends analytics from the browser to Rerun's server on every load (nothing
on our side can switch that off in 0.41: the page's analytics have no opt-out), checks GitHub
for a newer release, and fetches its examples and fonts from the internet. We put a small
HTTP server in front of the one `rerun --serve-web` runs: it forwards every request and adds a
policy that lets the page connect only to itself and to our gRPC server, so the browser itself
refuses everything else.
"""

from __future__ import annotations

import http.server
import logging
import threading
import urllib.error
import urllib.request
from typing import Any

__all__ = ["PageProxy", "content_security_policy"]

log = logging.getLogger("rerun")

FORWARD_TIMEOUT_S = 30.0
"""How long one forwarded request may take (the viewer's wasm is ~40 MB)."""
CACHED_SUFFIXES = (".js", ".wasm", ".ico", ".png")
"""Static assets fetched once from Rerun's server and then served from memory."""


def content_security_policy(grpc_origins: list[str]) -> str:
    """The policy: the page's own files, inline scripts and wasm; data only from `grpc_origins`."""
    connect = " ".join(["'self'", *grpc_origins])
    return (
        "default-src 'self'; "
        "script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; "
        "style-src 'self' 'unsafe-inline'; "
        "img-src 'self' data: blob:; "
        "font-src 'self' data:; "
        "worker-src 'self' blob:; "
        f"connect-src {connect}"
    )


class PageProxy:
    """Serves `upstream` (Rerun's web viewer server) on `host:port` with `policy` on every answer.

    Args:
        host: Interface to bind.
        port: Port to bind.
        upstream: Base URL of Rerun's own web server, e.g. http://127.0.0.1:PORT.
        policy: The Content-Security-Policy header.
    """

    def __init__(self, host: str, port: int, upstream: str, policy: str) -> None:
        self.upstream = upstream.rstrip("/")
        self.policy = policy
        self._cache: dict[str, tuple[int, str, bytes]] = {}
        self._lock = threading.Lock()
        proxy = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (the stdlib's name)
                status, ctype, body = proxy.fetch(self.path)
                self.send_response(status)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Content-Security-Policy", proxy.policy)
                self.send_header("X-Frame-Options", "DENY")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, fmt: str, *args: Any) -> None:
                log.debug("page: " + fmt, *args)

        self._server = http.server.ThreadingHTTPServer((host, port), Handler)
        self._server.daemon_threads = True
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="rerun-page", daemon=True
        )

    def fetch(self, path: str) -> tuple[int, str, bytes]:
        """Status, content type and body of `path` from upstream (static assets cached)."""
        cacheable = path.split("?", 1)[0].endswith(CACHED_SUFFIXES)
        if cacheable and (hit := self._cache.get(path)) is not None:
            return hit
        try:
            with urllib.request.urlopen(self.upstream + path, timeout=FORWARD_TIMEOUT_S) as r:
                answer = (
                    r.status,
                    r.headers.get("Content-Type", "application/octet-stream"),
                    r.read(),
                )
        except urllib.error.HTTPError as e:
            return e.code, "text/plain", e.read()
        except OSError as e:
            log.warning("the Rerun web server did not answer %s: %s", path, e)
            return 502, "text/plain", f"Rerun's web server did not answer: {e}".encode()
        if cacheable and answer[0] == 200:
            with self._lock:
                self._cache[path] = answer
        return answer

    def start(self) -> PageProxy:
        """Serves in a daemon thread."""
        self._thread.start()
        return self

    def close(self) -> None:
        """Stops serving and frees the port (started or not)."""
        if self._thread.is_alive():
            self._server.shutdown()
            self._thread.join()
        self._server.server_close()

"""The trainer's web page as an ASGI app: the page, its script and style, and a WebSocket.

Over `/ws` the server pushes the run's state (`TrainerView`) whenever it changes, and the page
sends clicks as `{"action": "reward"}` or `{"action": "punish"}`; each gets an answer
(`queued`, or `refused` with the reason). Clicks are validated and rate-limited by
`ClickQueue`. With a token every request must carry `?token=...`; a WebSocket opened from a
page of another origin, or a request for a host name not served here, is refused, so a web
site the trainer visits cannot click for them.
"""

from __future__ import annotations

import asyncio
import logging
import secrets
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import FileResponse, PlainTextResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from .clicks import ClickQueue, ClickRejected
from .source import TrainerView

__all__ = ["make_app"]

log = logging.getLogger("reward")

STATIC = Path(__file__).with_name("static")
"""The page, its script and its style."""
PUSH_PERIOD_S = 0.05
"""How often a page's connection checks for a new state: 20 updates/s at most."""
POLICY_VIOLATION = 1008
"""WebSocket close code for a refused connection (bad token or foreign origin)."""
HEADERS = {
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; frame-ancestors 'none'",
    "X-Frame-Options": "DENY",
    "Cache-Control": "no-store",
}
"""Only our own script, style and socket (and camera frames sent as data: URLs); never inside
another site's frame (no clickjacking)."""
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")
"""The names a page served on loopback is reached by."""
LOG_FIRST_REFUSALS = 5
"""Refused clicks of one reason logged one by one, then every LOG_REFUSALS_EVERY-th."""
LOG_REFUSALS_EVERY = 100


def make_app(
    view: TrainerView,
    queue: ClickQueue,
    token: str | None = None,
    hosts: Sequence[str] = LOOPBACK_HOSTS,
) -> Starlette:
    """The trainer's ASGI app.

    Args:
        view: The run's state the page shows.
        queue: Where the page's clicks go.
        token: If set, every request must carry `?token=<token>`.
        hosts: Host names a request may be addressed to ("*": any). On loopback this stops
            DNS rebinding: a site whose name resolves to 127.0.0.1 is still a foreign host.
    """

    def authorised(params: Any) -> bool:
        given = params.get("token")
        return token is None or (given is not None and secrets.compare_digest(given, token))

    async def page(request: Request) -> Response:
        if not authorised(request.query_params):
            return PlainTextResponse("a token is needed: open the page as /?token=...", 401)
        return FileResponse(STATIC / "index.html", media_type="text/html", headers=HEADERS)

    def static(name: str, media_type: str) -> Route:
        """A file the page loads: no secret in it, so no token (the page and socket need one)."""

        async def serve(_request: Request) -> Response:
            return FileResponse(STATIC / name, media_type=media_type, headers=HEADERS)

        return Route(f"/{name}", serve)

    async def socket(ws: WebSocket) -> None:
        origin = ws.headers.get("origin")
        if not authorised(ws.query_params) or (
            origin is not None and urlsplit(origin).netloc != ws.headers.get("host")
        ):
            log.warning("refused a page connection from %s (origin %s)", ws.client, origin)
            await ws.close(code=POLICY_VIOLATION)
            return
        await ws.accept()
        who = f"{ws.client.host}:{ws.client.port}" if ws.client else "page"
        log.info("page connected: %s", who)
        replies: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        receiver = asyncio.create_task(_receive(ws, queue, who, replies))
        try:
            await _push(ws, view, replies, receiver)
        except WebSocketDisconnect:
            pass  # the page went away while a state was on its way
        finally:
            receiver.cancel()
            log.info("page disconnected: %s", who)

    return Starlette(
        middleware=[Middleware(TrustedHostMiddleware, allowed_hosts=list(hosts))],
        routes=[
            Route("/", page),
            static("trainer.js", "text/javascript"),
            static("trainer.css", "text/css"),
            WebSocketRoute("/ws", socket),
        ],
    )


async def _receive(
    ws: WebSocket, queue: ClickQueue, who: str, replies: asyncio.Queue[dict[str, Any]]
) -> None:
    """Turns the page's messages into clicks; every one gets an answer."""
    while True:
        msg = await ws.receive()
        if msg["type"] == "websocket.disconnect":
            return
        try:
            click = queue.submit_message(msg.get("text"), who)
        except ClickRejected as e:
            n = queue.rejected[e.reason]
            if n <= LOG_FIRST_REFUSALS or n % LOG_REFUSALS_EVERY == 0:
                log.warning("refused click #%d from %s: %s", n, who, e)
            await replies.put({"type": "refused", "reason": e.reason})
            continue
        await replies.put({"type": "queued", "action": click.action})


async def _push(
    ws: WebSocket,
    view: TrainerView,
    replies: asyncio.Queue[dict[str, Any]],
    receiver: asyncio.Task[None],
) -> None:
    """Sends answers and every new state; the only task that writes to the socket."""
    seen = -1
    while not receiver.done():
        try:
            await ws.send_json(await asyncio.wait_for(replies.get(), PUSH_PERIOD_S))
        except TimeoutError:
            pass
        version, state = view.snapshot()
        if version != seen:
            seen = version
            await ws.send_json(state)

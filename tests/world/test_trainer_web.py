"""The trainer's web server on a real socket: the page, the token, the origin check, clicks."""

from __future__ import annotations

import json
import socket
import urllib.error
import urllib.request
from email.message import Message

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from runtime.hosts import is_loopback
from world_procs.trainer.clicks import BURST, ClickQueue
from world_procs.trainer.server import WebServer
from world_procs.trainer.source import TrainerView
from world_procs.trainer.web import make_app

TOKEN = "s3cret"


@pytest.fixture(scope="module")
def served():
    """One server with a token for the module's tests (port 0: any free one)."""
    queue, view = ClickQueue(), TrainerView("arm1d", 0.5, True)
    with WebServer(make_app(view, queue, TOKEN), "127.0.0.1", 0) as server:
        yield server, queue, view


def get(url: str) -> tuple[int, Message]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.headers
    except urllib.error.HTTPError as e:
        return e.code, e.headers


def ws_url(server: WebServer, query: str = f"?token={TOKEN}") -> str:
    return f"ws://127.0.0.1:{server.port}/ws{query}"


def test_page_needs_the_token_and_is_never_framed(served):
    server, _, _ = served
    assert get(server.url)[0] == 401
    assert get(server.url + "?token=wrong")[0] == 401
    status, headers = get(server.url + f"?token={TOKEN}")
    assert status == 200 and headers["X-Frame-Options"] == "DENY"
    assert "frame-ancestors 'none'" in headers["Content-Security-Policy"]
    assert get(server.url + "trainer.js")[0] == 200  # no secret in the script


@pytest.mark.parametrize(
    ("query", "origin"),
    [("", None), ("?token=wrong", None), (f"?token={TOKEN}", "http://evil.example")],
    ids=["no-token", "wrong-token", "foreign-origin"],
)
def test_socket_refused_without_token_or_from_another_site(served, query, origin):
    server, _, _ = served
    with pytest.raises(InvalidStatus), connect(ws_url(server, query), origin=origin):
        pass


def test_clicks_are_answered_and_rate_limited(served):
    server, queue, view = served
    view.update(step=7)
    origin = f"http://127.0.0.1:{server.port}"  # what a browser on the page sends
    with connect(ws_url(server), origin=origin) as ws:
        assert json.loads(ws.recv(timeout=5))["step"] == 7
        answers = []
        for _ in range(BURST + 2):
            ws.send(json.dumps({"action": "reward"}))
        ws.send("not a click")
        while len(answers) < BURST + 3:
            msg = json.loads(ws.recv(timeout=5))
            if msg["type"] != "state":
                answers.append(msg.get("reason", msg["type"]))
    assert answers == ["queued"] * BURST + ["rate_limited"] * 2 + ["bad_json"]
    assert [c.action for c in queue.drain()] == ["reward"] * BURST
    assert queue.rejected == {"rate_limited": 2, "bad_json": 1}


def test_a_taken_port_is_a_clear_error(served):
    server, queue, view = served
    with pytest.raises(OSError, match=f"cannot serve the trainer page on 127.0.0.1:{server.port}"):
        WebServer(make_app(view, queue), "127.0.0.1", server.port)


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("localhost", True),
        ("::1", True),
        ("0.0.0.0", False),
        ("10.0.0.2", False),
    ],
)
def test_loopback_hosts(host, loopback):
    assert is_loopback(host) is loopback


def test_a_foreign_host_name_is_refused_dns_rebinding(served):
    server, _, _ = served
    page = f"http://127.0.0.1:{server.port}/?token={TOKEN}"
    rebound = urllib.request.Request(page, headers={"Host": f"evil.example:{server.port}"})
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(rebound, timeout=5)
    assert e.value.code == 400
    assert get(page.replace("127.0.0.1", "localhost"))[0] == 200
    for name in ("evil.example", "localhost"):  # a rebound name is refused, ours is not
        sock = socket.create_connection(("127.0.0.1", server.port), timeout=5)
        url = f"ws://{name}:{server.port}/ws?token={TOKEN}"
        if name == "localhost":
            with connect(url, sock=sock) as ws:
                assert json.loads(ws.recv(timeout=5))["type"] == "state"
        else:
            with pytest.raises(InvalidStatus), connect(url, sock=sock):
                pass

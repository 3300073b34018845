"""The served Rerun viewer's process: analytics off, a taken port refused clearly, nothing left."""

from __future__ import annotations

import socket
import urllib.request

import pytest

from recorder.rerun_serve import ServedViewer, ViewerNotServed, rerun_env
from runtime.zenoh_config import free_port

pytest.importorskip("rerun_cli", reason="the served viewer needs rerun-sdk's CLI")


def _answers(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return True
    except OSError:
        return False


def test_rerun_processes_we_start_have_analytics_off_unless_the_user_opts_in():
    env = rerun_env({"FORCE_RERUN_ANALYTICS": "1", "PATH": "/bin"})
    assert env == {"CI": "1", "PATH": "/bin"}  # Rerun 0.41: CI disables it, FORCE would undo that
    mine = {"BECCA_RERUN_ANALYTICS": "1", "FORCE_RERUN_ANALYTICS": "1"}
    assert rerun_env(mine) == mine


def test_a_taken_web_port_is_refused_by_name_and_rerun_is_stopped():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        web, grpc = taken.getsockname()[1], free_port()
        with pytest.raises(ViewerNotServed, match=f"127.0.0.1:{web} is taken.*--web-port"):
            ServedViewer(web_port=web, grpc_port=grpc).start()
    assert not _answers(grpc)  # Rerun's gRPC server went with the refusal


def test_the_page_is_served_with_a_policy_that_keeps_the_browser_here():
    with ServedViewer(web_port=0, grpc_port=0) as served:
        with urllib.request.urlopen(served.web_url, timeout=10) as page:
            policy = page.headers["Content-Security-Policy"]
            assert b"re_viewer.js" in page.read()
        assert f"connect-src 'self' http://127.0.0.1:{served.grpc_port}" in policy
        assert "https:" not in policy and "*" not in policy
        web, grpc = served.web_port, served.grpc_port
    assert not _answers(web) and not _answers(grpc)

"""The served Rerun viewer's process: analytics off, a taken port refused clearly, nothing left."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
import urllib.request
import warnings
from pathlib import Path

import pytest
import zenoh

from recorder.rerun_serve import ServedViewer, ViewerNotServed, rerun_cli, rerun_env
from runtime.zenoh_config import free_port
from schemas.keys import RunKeys
from schemas.messages import Control, Reward, encode

pytest.importorskip("rerun_cli", reason="the served viewer needs rerun-sdk's CLI")

ROOT = Path(__file__).resolve().parents[2]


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


def test_a_taken_web_port_is_refused_by_name_before_rerun_starts():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        web, grpc = taken.getsockname()[1], free_port()
        with pytest.raises(ViewerNotServed, match=f"127.0.0.1:{web} is taken.*--web-port"):
            ServedViewer(web_port=web, grpc_port=grpc).start()
    assert not _answers(grpc)  # nothing was started


def test_a_taken_grpc_port_is_refused_by_name_and_the_page_freed():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        web, grpc = free_port(), taken.getsockname()[1]
        with pytest.raises(ViewerNotServed, match=f"127.0.0.1:{grpc} did not start.*--grpc-port"):
            ServedViewer(web_port=web, grpc_port=grpc).start()
    assert not _answers(web)


def test_the_page_is_served_with_a_policy_that_keeps_the_browser_here():
    with ServedViewer(web_port=0, grpc_port=0) as served:
        with urllib.request.urlopen(served.web_url, timeout=10) as page:
            policy = page.headers["Content-Security-Policy"]
            assert b"re_viewer.js" in page.read()
        assert f"connect-src 'self' http://127.0.0.1:{served.grpc_port}" in policy
        assert "https:" not in policy and "*" not in policy
        web, grpc = served.web_port, served.grpc_port
    assert not _answers(web) and not _answers(grpc)


def _saved_rows(rrd: Path, entity: str) -> int:
    """Rows of `entity` in a .rrd that `rerun --save` is still writing (0 while unreadable)."""
    from rerun.chunk import RrdReader

    try:
        with warnings.catch_warnings():  # a file still being written has no footer yet
            warnings.simplefilter("ignore")
            reader = RrdReader(rrd)
        stores = reader.recordings()
        chunks = reader.stream(store=stores[0]) if stores else ()
        return sum(c.num_rows for c in chunks if c.entity_path == entity)
    except (OSError, ValueError, RuntimeError):
        return 0


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_the_live_node_serves_the_bus_to_a_grpc_reader_with_our_layout(bus, tmp_path, view_names):
    """`recorder.rerun_node --serve` alone on a test bus; Rerun's own CLI reads the served URL."""
    run, grpc, n = f"live{bus.port}", free_port(), 20
    keys = RunKeys(run)
    alive = threading.Event()
    token = bus.session.liveliness().declare_subscriber(
        keys.alive("rerun"), lambda s: alive.set(), history=True
    )
    node = subprocess.Popen(
        [sys.executable, "-m", "recorder.rerun_node", "--run", run, "--serve", "--web-port", "0"]
        + ["--grpc-port", str(grpc), *bus.args()],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    reader = None
    try:
        assert alive.wait(30), node.stderr.read() if node.poll() is not None else "no token"
        token.undeclare()
        block = zenoh.CongestionControl.BLOCK
        pub = bus.session.declare_publisher(keys.reward, congestion_control=block)
        deadline = time.monotonic() + 10
        while not pub.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.05)
        for k in range(n):
            pub.put(encode(Reward(run=run, step=k, sender="reward", seq=k, value=k / n)))
        saved = tmp_path / "read.rrd"
        reader = subprocess.Popen(  # a gRPC client of the served URL, with its own server here
            [str(rerun_cli()), "--save", str(saved), "--bind", "127.0.0.1"]
            + ["--port", str(free_port()), f"rerun+http://127.0.0.1:{grpc}/proxy"],
            env=rerun_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 30
        while _saved_rows(saved, "/reward/value") < n and time.monotonic() < deadline:
            time.sleep(0.5)
        assert _saved_rows(saved, "/reward/value") == n
        assert "Reward: value, mean, mean of last 100" in view_names(saved)
        stop = Control(run=run, step=0, sender="supervisor", seq=0, kind="stop")
        bus.session.put(keys.control, encode(stop), congestion_control=block)
        assert node.wait(20) == 0, node.stderr.read()
    finally:
        for p in (reader, node):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert not _answers(grpc)  # the served viewer stopped with the node

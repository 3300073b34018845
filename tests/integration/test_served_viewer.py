"""`becca replay LOG --serve` as a person uses it: the page in a browser shows the recording.

A real arm3d run is recorded; `becca replay --serve` serves it; headless Chromium (WebGL in
SwiftShader) opens the printed URL. The viewer's own copy of what it received
(`save_recording()` of the page's `WebHandle`) must hold every entity of the log with as many
rows as `becca replay --rrd` writes, its active layout must be ours, and the page must not have
reached any other machine (analytics, update checks, fonts: blocked by the page's policy).
Both servers listen on loopback only, and Ctrl-C stops them.
"""

from __future__ import annotations

import base64
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from browser import chromium, off_machine_requests

from recorder.rerun_export import to_rrd
from runtime.zenoh_config import free_port

pytest.importorskip("mujoco", reason="the arm3d world needs MuJoCo")
pytest.importorskip("rerun", reason="the viewer needs rerun-sdk")

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]
STEPS = 40
PAGE_TIMEOUT_S = 120.0
"""Time for the page to load ~40 MB of wasm and receive the recording on a loaded box: with the
suite's two workers and a load beside them, 60 s once saw under half of the rows."""
EXPORT = """
const h = window._handle;
if (!h) return null;
let a;
try { a = arguments[0] === 'blueprint' ? h.save_blueprint() : h.save_recording(); }
catch (e) { return null; }  // no recording yet
let s = '';
for (let i = 0; i < a.length; i += 8192) s += String.fromCharCode.apply(null, a.subarray(i, i + 8192));
return btoa(s);
"""
"""The page's active recording (or blueprint) as .rrd bytes, base64: what the viewer holds."""


def _rows(rrd: Path) -> dict[str, int]:
    """Rows per entity of the recording (not the blueprint) in `rrd`."""
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    rows: dict[str, int] = {}
    if not reader.recordings():  # the page holds no recording yet
        return rows
    for chunk in reader.stream(store=reader.recordings()[0]):
        if not chunk.entity_path.startswith("/__"):  # the store's own properties
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def _listening(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp) of the sockets listening on `port`."""
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hexport = local.rsplit(":", 1)
            if state == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                out.add(addr)
    return out


def _page_export(browser, what: str, out: Path) -> bool:
    data = browser.execute_script(EXPORT, what)
    if not data:
        return False
    out.write_bytes(base64.b64decode(data))
    return True


@pytest.fixture(scope="module")
def arm3d_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    log = tmp_path_factory.mktemp("served") / "arm3d.mcap"
    run = subprocess.run(
        [*BECCA, "run", "arm3d", "--agent", "random", "--steps", str(STEPS), "--seed", "2"]
        + ["--no-progress", "--quiet", "--record", str(log)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
        env={**os.environ, "MUJOCO_GL": "egl"},
    )
    assert run.returncode == 0, run.stderr
    return log


@pytest.mark.timeout(240)
def test_the_served_viewer_shows_the_whole_log_in_our_layout_and_stays_on_this_machine(
    arm3d_log, tmp_path, view_names
):
    expected = _rows(Path(to_rrd(arm3d_log, tmp_path / "converted.rrd")["rrd"]))
    web, grpc = free_port(), free_port()
    proc = subprocess.Popen(
        [*BECCA, "replay", str(arm3d_log), "--serve", "--web-port", str(web)]
        + ["--grpc-port", str(grpc)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    browser = None
    try:
        info = json.loads(proc.stdout.readline() or "null")
        assert info is not None, proc.stderr.read()
        assert info["host"] == "127.0.0.1" and info["web_port"] == web
        assert info["grpc"] == f"rerun+http://127.0.0.1:{grpc}/proxy"
        for port in (web, grpc):
            assert _listening(port) == {"0100007F"}, port  # 127.0.0.1 only

        browser = chromium("1280,800", webgl=True, network_log=True)
        browser.get(info["viewer_url"])
        page_rrd, rows = tmp_path / "page.rrd", {}
        deadline = time.monotonic() + PAGE_TIMEOUT_S
        while time.monotonic() < deadline:
            if _page_export(browser, "recording", page_rrd):
                rows = _rows(page_rrd)
                if rows == expected:
                    break
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(1.0)
        assert rows == expected  # every entity, every row, as the conversion writes them
        assert rows["/reward/value"] == STEPS and rows["/world/fore"] == STEPS

        assert _page_export(browser, "blueprint", tmp_path / "layout.rrd")
        names = view_names(tmp_path / "layout.rrd")
        assert {"Run", "World", "Processes", "Robot", "Sensors", "Actions", "Logs"} <= names
        assert "Reward: value, mean, mean of last 100" in names
        assert {"world process", "agent process"} <= names
        blocked = off_machine_requests(browser)
        assert all(v.startswith("blocked:") for v in blocked.values()), blocked
    finally:
        if browser is not None:
            browser.quit()
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert proc.returncode == 0
    assert not _listening(web) and not _listening(grpc)  # Rerun's server went with it

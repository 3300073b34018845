"""What runs beside the fast loop (one Zenoh thread per loop process, `launch.placement`) loses
nothing: a 200 KB message put from a handler on one Zenoh thread goes through at once, and a run
with a recorder, a viewer and a camera of 230 KB frames has every step and every frame."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh
from becca_procs import BECCA, ROOT
from test_restarts_lose_nothing import assert_every_step_recorded
from test_scheduling_options import last_stats

from launch.placement import ZENOH_RUNTIME_ONE_THREAD
from recorder.reader import LogReader
from runtime.zenoh_config import ZenohSettings, build_config, free_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

HERE = Path(__file__).resolve().parent


def test_a_200_kb_message_put_from_a_handler_on_one_zenoh_thread_goes_through():
    port = free_port()
    zs = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    env = {**os.environ, "ZENOH_RUNTIME": ZENOH_RUNTIME_ONE_THREAD, "PYTHONPATH": str(HERE)}
    cmd = [sys.executable, "-m", "echo_node", "--run", "echo"]
    cmd += ["--zenoh.connect", f"tcp/127.0.0.1:{port}", "--zenoh.multicast", "False"]
    with zenoh.open(build_config(zs)) as session:
        alive = threading.Event()
        session.liveliness().declare_subscriber(
            "becca/echo/@alive/echo", lambda s: alive.set(), history=True
        )
        back: list[float] = []
        arrived = threading.Event()
        session.declare_subscriber(
            "becca/echo/out", lambda s: (back.append(len(s.payload)), arrived.set())
        )
        pub = session.declare_publisher(
            "becca/echo/in", congestion_control=zenoh.CongestionControl.BLOCK
        )
        echo = subprocess.Popen(cmd, cwd=ROOT, env=env, stdin=subprocess.DEVNULL)
        try:
            assert alive.wait(30), "the echo process never came up"
            time.sleep(0.3)
            worst = 0.0
            for i in range(10):
                arrived.clear()
                t0 = time.perf_counter()
                pub.put(bytes([i]) * 200_000)
                assert arrived.wait(4.0), f"message {i} never came back (the put stalled)"
                worst = max(worst, time.perf_counter() - t0)
            assert back == [200_000] * 10
            assert worst < 2.0, worst  # a stalled put waits 5 s, then is lost
        finally:
            echo.terminate()
            assert echo.wait(10) == 0


def test_a_recorder_a_viewer_and_a_camera_beside_the_fast_loop_lose_nothing(tmp_path):
    from rerun.chunk import RrdReader

    steps, log, rrd = 1000, tmp_path / "run.mcap", tmp_path / "live.rrd"
    launch = tmp_path / "beside.toml"
    launch.write_text(
        f'[run]\nname = "beside"\ntask = "grid1d"\nsteps = {steps}\nseed = 1\n\n'
        "[process.world]\n[process.preprocess]\n[process.reward]\n[process.agent]\n"
        f'[process.recorder]\nmodule = "recorder.node"\nout = "{log}"\n'
        f'[process.rerun]\nmodule = "recorder.rerun_node"\nsave = "{rrd}"\n'
        '[process.camera]\nmodule = "launch.bench.camera"\nwidth = 320\nheight = 240\n'
    )
    r = subprocess.run(
        [*BECCA, "launch", str(launch), "--json", "--no-progress"], cwd=ROOT,
        capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["rewards_received"] == steps
    stats = last_stats(log)
    loop = ("world", "preprocess", "reward", "agent")
    assert all(stats[n]["zenoh_threads"].keys() == {"app"} for n in loop)  # the fast path

    assert assert_every_step_recorded(log, "beside") == steps - 1
    frames = [m for m in LogReader(log).messages() if m.topic.endswith("camera/image")]
    assert len(frames) == stats["camera"]["frames_sent"] > 0
    assert all(len(m.data) > 230_000 for m in frames)
    logged: dict[str, set[int]] = {}  # the viewer logs a re-send again: count steps, not rows
    for chunk in RrdReader(rrd).stream():
        if "step" in chunk.timeline_names:
            got = chunk.to_record_batch().column("step").to_pylist()
            logged.setdefault(chunk.entity_path, set()).update(got)
    for entity in ("/reward/value", "/sensors/values", "/actions/values"):
        assert logged[entity] == set(range(steps)), entity

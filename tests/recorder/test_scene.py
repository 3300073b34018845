"""The world's scene reaches whoever draws or records it, whenever they start.

A real arm3d world process on the test bus, started by this test as the supervisor would; a
recorder and a live viewer that start before it, or after it has published its scene, each end
up with the scene: by the put, or by asking the world's queryable. A split recording carries
the scene into every file.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh
from conftest import ROOT, Bus

from recorder.reader import LogReader
from recorder.writer import LogWriter
from schemas.keys import RunKeys
from schemas.messages import Control, WorldScene, decode, encode

pytest.importorskip("mujoco", reason="the arm3d world needs MuJoCo")

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

TASK = "arm3d"
SHAPES = {"/world/upper/upper", "/world/fore/fore", "/world/waist/waist", "/world/scene/base"}
"""The static entities a viewer draws from arm3d's scene."""


class World:
    """`python -m world_procs.nodes.world --task arm3d` on the test bus, started by `start()`."""

    def __init__(self, bus: Bus, run: str) -> None:
        self.bus, self.keys = bus, RunKeys(run)
        self.scenes: list[bytes] = []
        self._seen = threading.Event()

        def on_scene(sample: zenoh.Sample) -> None:
            self.scenes.append(sample.payload.to_bytes())
            self._seen.set()

        self._sub = bus.session.declare_subscriber(self.keys.scene, on_scene)
        self._control = bus.session.declare_publisher(self.keys.control)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "world_procs.nodes.world", "--run", run, "--task", TASK]
            + ["--step-timeout-s", "60", *bus.args()],
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )

    def start(self) -> bytes:
        """Sends `start` until the world's scene comes back (the world ignores re-sent starts)."""
        msg = encode(Control(run=self.keys.run, step=0, sender="supervisor", kind="start", seed=1))
        deadline = time.monotonic() + 60
        while not self._seen.wait(0.2):
            assert self.proc.poll() is None, self.proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the world never published its scene"
            self._control.put(msg)
        return self.scenes[0]

    def stop(self) -> None:
        stop = Control(run=self.keys.run, step=0, sender="supervisor", kind="stop", seq=1)
        self._control.put(encode(stop))
        try:
            self.proc.wait(20)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.stderr.close()
            self._sub.undeclare()


@pytest.fixture
def world(bus):
    started: list[World] = []

    def make(run: str) -> World:
        started.append(World(bus, run))
        return started[-1]

    yield make
    for w in started:
        if w.proc.poll() is None:
            w.proc.kill()


def _scenes_in(log: Path) -> list[WorldScene]:
    return [decode(m.data) for m in LogReader(log).messages() if m.schema == WorldScene.SCHEMA]


@pytest.mark.parametrize("recorder_first", [True, False], ids=["recorder-first", "recorder-late"])
def test_the_recorder_keeps_the_scene_once_whenever_it_starts(
    bus, world, recorder, tmp_path, recorder_first
):
    run = f"scene-{os.getpid()}-{int(recorder_first)}"
    out = tmp_path / "run.mcap"
    w = world(run)
    rec = recorder(run, out) if recorder_first else None
    published = w.start()
    if rec is None:
        rec = recorder(run, out)  # after the world's one put: it has to ask
    time.sleep(1.0)  # the late recorder's query and its answer
    w.stop()  # the run's `stop` finishes the recorder's file too
    assert rec.wait() == 0, rec.stderr()
    scenes = _scenes_in(out)
    assert len(scenes) == 1, f"{len(scenes)} scenes in the log"
    assert encode(scenes[0]) == published  # the same bytes, however they came
    assert list(scenes[0].scene.bodies) == ["waist", "upper", "fore"]


def test_a_viewer_started_after_the_scene_went_out_asks_for_it(bus, world, tmp_path):
    from rerun.chunk import RrdReader

    run = f"scene-view-{os.getpid()}"
    w = world(run)
    w.start()
    rrd = tmp_path / "late.rrd"
    viewer = subprocess.Popen(
        [sys.executable, "-m", "recorder.rerun_node", "--run", run, "--save", str(rrd)]
        + bus.args(),
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while not (rrd.exists() and SHAPES <= _static(rrd)):
            assert viewer.poll() is None, viewer.stderr.read().decode()
            assert time.monotonic() < deadline, "the late viewer drew no shapes"
            time.sleep(0.5)
    finally:
        w.stop()
        viewer.send_signal(signal.SIGTERM)
        viewer.wait(20)
        viewer.stderr.close()
    assert SHAPES <= {c.entity_path for c in RrdReader(rrd).stream() if c.is_static}


def _static(rrd: Path) -> set[str]:
    from rerun.chunk import RrdReader

    try:
        return {c.entity_path for c in RrdReader(rrd).stream() if c.is_static}
    except Exception:  # the viewer is still writing the file: try again
        return set()


def test_every_file_of_a_split_recording_begins_with_the_scene(tmp_path):
    from recorder.envelope import peek

    scene = encode(WorldScene(run="r", step=0, sender="world", scene=_arm3d_scene()))
    w = LogWriter(tmp_path / "split.mcap", {"run": "r"}, split_size=1)
    w.write("becca/r/world/scene", scene, 1, peek(scene), carry=True)
    for t in range(2, 5):
        stop = encode(Control(run="r", step=t, sender="x", kind="stop"))
        w.tick()  # over split_size: the next message opens a new file
        w.write("becca/r/supervisor/control", stop, t, peek(stop))
    w.close()
    assert len(w.files) == 4
    for f in w.files:
        first = next(LogReader(f).messages())
        assert first.schema == WorldScene.SCHEMA and first.data == scene, f
    assert w.messages == 4  # the carried copies are not messages received


def _arm3d_scene():
    from world_procs.registry import make

    with make(TASK) as task:
        return task.world.scene()

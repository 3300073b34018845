"""A recorded arm3d run, converted to .rrd, draws every arm link and moves it each step.

The shapes come from the world's scene in the log: the conversion runs where MuJoCo and
Gymnasium cannot be imported, and a log without the scene still converts, saying so.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from recorder.reader import LogReader
from recorder.rerun_bodies import shape_archetype
from recorder.rerun_export import to_rrd
from schemas.messages import WorldScene
from schemas.scene import BODY_QUAT, BODY_XYZ
from schemas.specs import ArraySpec
from world_procs.mujoco.arm3d import BODIES
from world_procs.mujoco.bodies import body_specs
from world_procs.registry import make

pytest.importorskip("mujoco", reason="the arm3d world needs MuJoCo")
pytest.importorskip("rerun", reason="the conversion needs rerun-sdk")

ROOT = Path(__file__).resolve().parents[2]
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]
STEPS = 30
"""Long enough for the random agent to move the arm's hand out of its first cell."""
LINKS = {f"/world/{b}" for b in BODIES}


@pytest.fixture(scope="module")
def arm3d_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real `becca run arm3d --record` log."""
    log = tmp_path_factory.mktemp("arm3d") / "arm3d.mcap"
    run = subprocess.run(
        [*BECCA, "run", "arm3d", "--agent", "random", "--steps", str(STEPS), "--seed", "3"]
        + ["--no-progress", "--record", str(log)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert run.returncode == 0, run.stderr
    return log


@pytest.fixture(scope="module")
def arm3d_rrd(arm3d_log: Path) -> Path:
    """The arm3d log converted with `to_rrd`."""
    return Path(to_rrd(arm3d_log, arm3d_log.with_suffix(".rrd"))["rrd"])


def _chunks(rrd: Path) -> Iterator[tuple[str, bool, dict[str, list]]]:
    from rerun.chunk import RrdReader

    for chunk in RrdReader(rrd).stream():
        batch = chunk.to_record_batch()
        yield (
            chunk.entity_path,
            chunk.is_static,
            {n: batch.column(n).to_pylist() for n in batch.schema.names if n != "log_time"},
        )


def test_every_link_has_a_transform_at_every_step_and_moves(arm3d_rrd):
    steps: dict[str, list[int]] = {b: [] for b in LINKS}
    xyz: dict[str, list[list[float]]] = {b: [] for b in LINKS}
    quat: dict[str, list[list[float]]] = {b: [] for b in LINKS}
    for path, static, cols in _chunks(arm3d_rrd):
        if path in LINKS and not static:
            steps[path] += cols["step"]
            xyz[path] += [t[0] for t in cols["Transform3D:translation"]]
            quat[path] += [q[0] for q in cols["Transform3D:quaternion"]]
    for link in LINKS:
        assert sorted(steps[link]) == list(range(STEPS)), link
    assert "/world/body" not in {p for p, _, _ in _chunks(arm3d_rrd)}  # bodies replace it
    fore = np.array(xyz["/world/fore"])
    waist = np.array(xyz["/world/waist"])
    assert np.ptp(fore, axis=0).max() > 0.05  # the elbow travelled over the run
    np.testing.assert_allclose(waist, [[0.0, 0.0, 0.3]] * STEPS, atol=1e-6)  # the waist stays put
    assert np.ptp(np.array(quat["/world/upper"]), axis=0).max() > 0.05  # but the upper arm turns


def test_link_shapes_are_static_and_sized_from_the_model(arm3d_rrd):
    static = {path: cols for path, is_static, cols in _chunks(arm3d_rrd) if is_static}
    assert static["/world/upper/upper"]["Capsules3D:lengths"] == [[pytest.approx(0.4)]]
    assert static["/world/upper/upper"]["Capsules3D:radii"] == [[pytest.approx(0.025)]]
    assert static["/world/fore/fore"]["Capsules3D:radii"] == [[pytest.approx(0.02)]]
    assert static["/world/waist/waist"]["Ellipsoids3D:half_sizes"] == [[[pytest.approx(0.05)] * 3]]
    assert "Cylinders3D:radii" in static["/world/scene/base"]


def test_the_converted_recording_opens_on_the_robot_beside_reward_and_bars(arm3d_rrd, view_names):
    names = view_names(arm3d_rrd)
    assert {"Run", "Robot", "Sensors", "Actions", "World", "Processes", "world process"} <= names
    assert not any(n.startswith("Camera") for n in names)  # arm3d has no camera


def test_the_log_holds_the_world_scene_once_and_its_camera_is_drawn(arm3d_log, arm3d_rrd):
    scenes = [m for m in LogReader(arm3d_log).messages() if m.schema == WorldScene.SCHEMA]
    assert len(scenes) == 1 and scenes[0].topic.endswith("/world/scene")
    static = {path: cols for path, is_static, cols in _chunks(arm3d_rrd) if is_static}
    view = static["/world/scene/cameras/view"]  # arm3d.xml's `view` camera, fovy 45
    assert view["Transform3D:translation"] == [[pytest.approx([1.3, -1.1, 1.0])]]
    assert "Pinhole:image_from_camera" in view


def test_a_capsule_spans_its_geom_from_end_to_end():
    import rerun as rr

    with make("arm3d") as task:
        scene = task.world.scene()
    upper = scene.bodies["upper"][0]  # fromto 0 0 0 -> 0.4 0 0
    capsule = shape_archetype(rr, upper, scene)
    start = capsule.translations.as_arrow_array().to_pylist()[0]
    q = capsule.quaternions.as_arrow_array().to_pylist()[0]  # x, y, z, w
    x, y, z, w = q
    axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])  # R e_z
    ends = {tuple(np.round(start, 6)), tuple(np.round(start + 0.4 * axis, 6))}
    assert ends == {(0.0, 0.0, 0.0), (0.4, 0.0, 0.0)}


def test_arm3d_observation_carries_named_float32_body_poses():
    specs = body_specs(BODIES)
    assert specs[BODY_XYZ].labels == BODIES and specs[BODY_QUAT].shape == (3, 4)
    assert specs[BODY_XYZ].dtype == "float32"
    with pytest.raises(ValueError, match="2 labels for shape"):
        ArraySpec("body_xyz", (3, 3), labels=("a", "b"))


def test_live_rerun_process_draws_the_arm3d_links(tmp_path, view_names):
    rrd = tmp_path / "live.rrd"
    launch = tmp_path / "live.toml"
    launch.write_text(
        f"[run]\ntask = 'arm3d'\nsteps = {STEPS}\n\n"
        "[process.world]\n[process.preprocess]\n[process.reward]\n"
        "[process.agent]\nagent = 'random'\n\n"
        f"[process.rerun]  # `becca run --rerun`, saved: no viewer here\n"
        f"module = 'recorder.rerun_node'\nsave = '{rrd}'\n"
    )
    run = subprocess.run(
        [*BECCA, "launch", str(launch), "--no-progress", "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert run.returncode == 0, run.stderr
    rows: dict[str, int] = {}
    for path, _, cols in _chunks(rrd):
        rows[path] = rows.get(path, 0) + len(cols["rerun.controls.RowId"])
    assert all(rows[link] == STEPS for link in LINKS), rows
    assert rows["/world/fore/fore"] == 1 and rows["/world/scene/base"] == 1
    assert {"Robot", "Reward: value, mean, mean of last 100", "agent process"} <= view_names(rrd)


NO_SIMULATOR = textwrap.dedent(
    """
    import importlib.abc, sys

    class NotInstalled(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("mujoco", "gymnasium"):
                raise ImportError(f"{name} is not installed on this machine")

    sys.meta_path.insert(0, NotInstalled())
    from launch.cli import main
    try:
        main(sys.argv[1:])
    finally:
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("mujoco", "gymnasium"))
        assert not loaded, loaded
    """
)
"""`becca ARGS` in a process where importing MuJoCo or Gymnasium fails, as on a machine without them."""


def test_a_log_opens_in_rerun_where_mujoco_and_gymnasium_cannot_be_imported(arm3d_log, tmp_path):
    rrd = tmp_path / "elsewhere.rrd"
    done = subprocess.run(
        [sys.executable, "-c", NO_SIMULATOR, "replay", str(arm3d_log), "--rrd", str(rrd)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert done.returncode == 0, done.stderr
    static = {path for path, is_static, _ in _chunks(rrd) if is_static}
    assert {"/world/upper/upper", "/world/fore/fore", "/world/scene/base"} <= static
    moving = {path for path, is_static, _ in _chunks(rrd) if not is_static}
    assert LINKS <= moving


def _without_scene(src: Path, dst: Path) -> None:
    """A copy of the log `src` as a recorder that knew no scene wrote it: no becca.scene."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with src.open("rb") as f, dst.open("wb") as out:
        reader = make_reader(f)
        w = Writer(out)
        w.start(profile="becca", library="test")
        ids: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages():
            if schema is not None and schema.name == WorldScene.SCHEMA:
                continue
            if channel.id not in ids:
                sid = w.register_schema(schema.name, schema.encoding, schema.data) if schema else 0
                ids[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, sid, dict(channel.metadata)
                )
            w.add_message(ids[channel.id], message.log_time, message.data, message.publish_time)
        w.finish()


def test_an_old_log_without_the_scene_converts_and_says_what_is_missing(
    arm3d_log, tmp_path, caplog
):
    old = tmp_path / "old.mcap"
    _without_scene(arm3d_log, old)
    with caplog.at_level(logging.WARNING, logger="replay"):
        to_rrd(old, tmp_path / "old.rrd")
    said = [r.getMessage() for r in caplog.records if "becca.scene" in r.getMessage()]
    assert (
        said
        and "3 bodies are drawn as unnamed frames (body_0, ...) without their shapes" in said[0]
    )
    chunks = list(_chunks(tmp_path / "old.rrd"))
    assert {"/world/body_0", "/world/body_1", "/world/body_2"} <= {p for p, _, _ in chunks}
    assert not any(p.startswith("/world/upper") for p, _, _ in chunks)
    logged = [c for p, _, c in chunks if p == "/logs/recorder"]
    assert any("becca.scene" in t for c in logged for row in c["TextLog:text"] for t in row)


MESH_MODEL = """
<mujoco>
  <asset><mesh name="tetra" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/></asset>
  <worldbody>
    <body name="b" pos="0 0 1">
      <freejoint/>
      <geom name="shell" type="mesh" mesh="tetra" rgba="0 1 0 1"/>
      <camera name="eye" pos="0 0 0.2" fovy="50"/>
    </body>
    <body name="other"><camera name="elsewhere"/></body>
  </worldbody>
</mujoco>
"""


def test_a_mesh_travels_in_the_scene_and_is_drawn_as_a_mesh(tmp_path):
    import mujoco
    import rerun as rr

    from recorder.rerun_export import RerunSink
    from schemas.messages import decode, encode
    from world_procs.mujoco.bodies import scene_of

    scene = scene_of(mujoco.MjModel.from_xml_string(MESH_MODEL), ("b",), eye="eye", eye_size=(8, 6))
    (shell,) = scene.bodies["b"]
    assert shell.kind == "mesh" and scene.meshes[shell.mesh].faces.shape == (4, 3)
    assert [(c.name, c.body, c.resolution) for c in scene.cameras] == [("eye", "b", (8, 6))]
    data = encode(WorldScene(run="m", step=0, sender="world", scene=scene))
    assert decode(data, WorldScene).scene == scene
    rec = rr.RecordingStream("becca-test")
    rec.save(str(tmp_path / "mesh.rrd"))
    sink = RerunSink(rec)
    sink.add("becca/m/world/scene", 1, data)
    sink.finish()
    rec.disconnect()
    static = {path: cols for path, is_static, cols in _chunks(tmp_path / "mesh.rrd") if is_static}
    assert len(static["/world/b/shell"]["Mesh3D:vertex_positions"][0]) == 4
    assert "Pinhole:image_from_camera" in static["/world/b/cameras/eye"]

"""A recorded arm3d run, converted to .rrd, draws every arm link and moves it each step."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from recorder.rerun_blueprint import view_names
from recorder.rerun_bodies import shape_archetype
from recorder.rerun_export import to_rrd
from schemas.specs import ArraySpec
from world_procs.mujoco.arm3d import BODIES
from world_procs.mujoco.bodies import BODY_QUAT, BODY_XYZ, body_specs, scene_for_task

pytest.importorskip("mujoco", reason="the arm3d world needs MuJoCo")
pytest.importorskip("rerun", reason="the conversion needs rerun-sdk")

ROOT = Path(__file__).resolve().parents[2]
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]
STEPS = 30
"""Long enough for the random agent to move the arm's hand out of its first cell."""
LINKS = {f"/world/{b}" for b in BODIES}


@pytest.fixture(scope="module")
def arm3d_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real `becca run arm3d --record` log converted with `to_rrd`."""
    tmp = tmp_path_factory.mktemp("arm3d")
    log = tmp / "arm3d.mcap"
    run = subprocess.run(
        [*BECCA, "run", "arm3d", "--agent", "random", "--steps", str(STEPS), "--seed", "3"]
        + ["--no-progress", "--record", str(log)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert run.returncode == 0, run.stderr
    return Path(to_rrd(log, tmp / "arm3d.rrd")["rrd"])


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


def test_the_converted_recording_opens_on_the_robot_beside_reward_and_bars(arm3d_rrd):
    names = view_names(arm3d_rrd)
    assert {"Run", "Robot", "Sensors", "Actions", "World", "Processes", "world process"} <= names
    assert not any(n.startswith("Camera") for n in names)  # arm3d has no camera


def test_a_capsule_spans_its_geom_from_end_to_end():
    import rerun as rr

    upper = scene_for_task("arm3d").bodies["upper"][0]  # fromto 0 0 0 -> 0.4 0 0
    capsule = shape_archetype(rr, upper)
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


def test_live_rerun_process_draws_the_arm3d_links(tmp_path):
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

"""The MuJoCo robot worlds arm3d, handeye and visual_search: models, controllers, seeds, cameras.

Their oracles and whole `becca` runs are tested with the other MuJoCo worlds in test_mujoco_worlds.py.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the MuJoCo worlds need mujoco (uv add mujoco==4.0.1)")

from mujoco_runs import assert_seeds_reproduce_and_differ, becca, command, summary  # noqa: E402

from world_procs.mujoco import arm3d, camera, camera_sensors, handeye, visual_search  # noqa: E402
from world_procs.registry import make  # noqa: E402


def test_arm3d_inverse_kinematics_puts_the_hand_on_every_cell_centre():
    physics = arm3d.Arm3DPhysics()
    for cell in np.ndindex(arm3d.SHAPE):
        centre = arm3d.cell_to_position(cell)
        physics.reset(arm3d.inverse_kinematics(centre))
        np.testing.assert_allclose(physics.hand, centre, atol=1e-9)
        assert tuple(arm3d.position_to_cell(physics.hand)) == cell
    with pytest.raises(ValueError, match="out of reach"):
        arm3d.inverse_kinematics(np.array([2.0, 0.0, 0.3]))


def test_arm3d_reaches_every_cell_in_one_agent_step():
    world = arm3d.Arm3DWorld()
    obs = world.reset(seed=0)
    moves = 0
    for cell in np.ndindex(arm3d.SHAPE):
        while not np.array_equal(obs["target"], cell):
            obs = world.step(command(np.clip(np.array(cell) - obs["target"], -1, 1)))
            moves += 1
            np.testing.assert_array_equal(obs["position"], obs["target"])
            off = obs["xyz"] - arm3d.cell_to_position(obs["target"])
            assert np.abs(off).max() < 0.02, (obs["target"], off)
    for step in ([-1, -1, -1], [1, 1, 1]):  # all three axes at once, both ways
        obs = world.step(command(step))
        np.testing.assert_array_equal(obs["position"], obs["target"])
    assert moves >= arm3d.N_CELLS - 1 and np.abs(obs["velocity"]).max() < 1.0


def test_arm3d_seeds_reproduce_and_differ():
    assert_seeds_reproduce_and_differ(arm3d.Arm3DWorld, ("position", "joints", "velocity"))


def test_arm3d_sensors_and_reward():
    task = make("arm3d")
    pre, calc = task.preprocess, task.reward
    assert pre.n_sensors == 50 and pre.n_actions == 6
    s = pre.sensors({"position": np.array([3, 1, 1])})
    assert s.sum() == 1.0 and pre.sensor_names[int(np.argmax(s))] == "cell_3_1_1"
    cmd = pre.command(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 1.0]))  # +x, -x cancel
    assert cmd["step"].tolist() == [0, 1, -1] and cmd["effort"][0] == 4.0
    assert calc.reward({"position": np.array(arm3d.REWARD_CELL), "effort": np.zeros(1)}) == 1.0
    assert calc.reward({"position": np.array([0, 0, 0]), "effort": np.ones(1)}) == -0.01


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_visual_search_run_completes_and_its_log_shows_poses_and_frames(tmp_path):
    pytest.importorskip("rerun", reason="the Rerun conversion needs rerun-sdk")
    log = tmp_path / "vs.mcap"
    args = ["run", "visual_search", "--agent", "random", "--steps", "40", "--json"]
    result = summary(becca([*args, "--no-progress", "--record", str(log)]))
    assert result["task"] == "visual_search" and result["rewards_received"] == 40
    entities = summary(becca(["replay", str(log), "--rrd", str(tmp_path / "vs.rrd")]))["entities"]
    assert entities["world/robot"] >= 40  # the robot body's pose, every step
    assert entities["obs/image"] == entities["world/robot"]  # and its camera's frame
    assert entities["world/robot/chassis"] == 1  # its shapes, once


def test_camera_backend_and_frames():
    assert camera.gl_backend() in camera.BACKENDS
    physics = handeye.HandEyePhysics()
    physics.reset(handeye.cell_angles(np.array([0, 0])))
    with camera.Camera(physics.model, handeye.EYE, 48, 32) as eye:
        frame = eye.render(physics.data)
        again = eye.render(physics.data)
    assert frame.shape == (32, 48, 3) and frame.dtype == np.uint8
    assert frame.std() > 10 and np.array_equal(frame, again)  # the checkered wall, not blank
    with pytest.raises(RuntimeError, match="closed"):
        eye.render(physics.data)


def test_a_camera_made_in_one_thread_renders_in_another_and_closes_in_the_first():
    import threading

    physics = handeye.HandEyePhysics()
    physics.reset(handeye.cell_angles(np.array([1, 2])))
    eye = camera.Camera(physics.model, handeye.EYE, 16, 16)  # as a world: made in main
    here = eye.render(physics.data)
    frames = []
    stepper = threading.Thread(target=lambda: frames.append(eye.render(physics.data)))
    stepper.start()  # stepped from the bus's callback thread
    stepper.join()
    eye.close()  # and closed in main again, once, with no EGL_BAD_ACCESS
    eye.close()
    assert np.array_equal(frames[0], here) and here.std() > 10
    assert not any(t.name.startswith("gl-") for t in threading.enumerate())  # its thread ended


def test_camera_backend_error_names_the_choices(monkeypatch):
    monkeypatch.setattr(camera, "_chosen", None)
    monkeypatch.setenv("MUJOCO_GL", "glx")
    with pytest.raises(camera.RenderingUnavailable, match="egl.*osmesa"):
        camera.gl_backend()
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setattr(camera, "_probe", lambda backend: f"no {backend} here")
    with pytest.raises(camera.RenderingUnavailable, match="no egl here.*no osmesa here.*apt-get"):
        camera.gl_backend()


def test_blocks_average_uneven_sides():
    values = np.arange(64 * 64, dtype=np.float64).reshape(64, 64)
    out = camera_sensors.blocks(values, 10)
    assert out.shape == (10, 10)
    assert out[0, 0] == values[:6, :6].mean() and out[9, 9] == values[57:, 57:].mean()


def test_handeye_occlusion_changes_the_reward():
    world = handeye.HandEyeWorld()
    task = make("handeye")
    obs = world.reset(seed=0)
    rewards = {}
    for cell in [(2, 2), (1, 2), (0, 0), (4, 4)]:
        obs = _drive(world, obs, cell)
        rewards[cell] = task.reward.reward(obs)
        assert obs["image"].std() > 10  # a non-trivial frame
        assert task.preprocess.sensors(obs).shape == (60,)
    assert rewards[(2, 2)] > 0.8  # hand centred in front of the eye
    assert 0.05 < rewards[(1, 2)] < rewards[(2, 2)]  # one step off: partly covered
    assert rewards[(0, 0)] == rewards[(4, 4)] == 0.0  # hand out of the window
    world.close()
    world.close()


def _drive(world, obs: dict, cell: tuple[int, ...]) -> dict:
    """Steps the world's target to `cell`, checking the arm reaches each cell on the way."""
    while not np.array_equal(obs["target"], cell):
        obs = world.step(command(np.clip(np.array(cell) - obs["target"], -1, 1)))
        np.testing.assert_array_equal(obs["position"], obs["target"])
        off = obs["joints"] - handeye.cell_angles(obs["target"])
        assert np.abs(off).max() < 0.03, (obs["target"], off)
    return obs


def test_handeye_reaches_every_joint_cell_in_one_agent_step():
    world = handeye.HandEyeWorld()
    obs = world.reset(seed=1)
    for cell in np.ndindex(handeye.SHAPE):
        obs = _drive(world, obs, cell)
    world.close()


def test_handeye_seeds_reproduce_and_differ():
    keys = ("joints", "image")
    assert_seeds_reproduce_and_differ(handeye.HandEyeWorld, keys, steps=5, others=(4, 5))


def _path(rules, start: tuple[int, ...], goal: tuple[int, ...]) -> list[list[int]]:
    """The shortest list of (forward, turn) steps from `start` to `goal` under `rules`."""
    steps = [[f, t] for f in (-1, 0, 1) for t in (-1, 0, 1) if f or t]
    came: dict[tuple[int, ...], tuple[tuple[int, ...], list[int]] | None] = {start: None}
    frontier = [start]
    while goal not in came:
        reached = []
        for pose in frontier:
            for step in steps:
                nxt = tuple(int(i) for i in rules.move(np.array(pose), np.array(step)))
                if nxt not in came:
                    came[nxt] = (pose, step)
                    reached.append(nxt)
        frontier = reached
    path = []
    while came[goal] is not None:
        goal, step = came[goal]
        path.append(step)
    return path[::-1]


def test_visual_search_drives_to_every_pose_in_one_agent_step():
    world = visual_search.VisualSearchWorld()
    obs = world.reset(seed=2)
    for pose in np.ndindex(visual_search.SHAPE):  # all 72, by shortest paths of any step
        for step in _path(world.rules, tuple(int(i) for i in obs["target"]), pose):
            obs = world.step(command(step))
            np.testing.assert_array_equal(obs["position"], obs["target"])
            off = obs["xyz"][:2] - visual_search.cell_to_position(obs["target"])
            assert np.abs(off).max() < 0.1, (obs["target"], off)
        assert tuple(obs["position"]) == pose
    world.close()
    world.close()


def test_visual_search_rules_turn_then_move_along_the_heading():
    rules = visual_search.VisualSearchRules()
    assert rules.move(np.array([1, 1, 0]), np.array([1, 0])).tolist() == [2, 1, 0]
    assert rules.move(np.array([1, 1, 0]), np.array([1, 1])).tolist() == [2, 2, 1]  # diagonal
    assert rules.move(np.array([1, 1, 2]), np.array([-1, 0])).tolist() == [1, 0, 2]  # back
    assert rules.move(np.array([2, 1, 1]), np.array([1, 0])).tolist() == [2, 1, 1]  # off the edge
    assert rules.move(np.array([0, 0, 0]), np.array([0, -1])).tolist() == [0, 0, 7]  # wraps


def test_visual_search_contrast_and_modes():
    task = make("visual_search")
    world = visual_search.VisualSearchWorld(switch_steps=3)
    obs = world.reset(seed=0)
    modes = []
    for _ in range(7):
        modes.append(int(obs["seek"][0]))
        obs = world.step(command([0, 0]))
    assert modes == [0, 0, 0, 1, 1, 1, 0]
    contrasts = visual_search.rendered_contrasts()
    bold = contrasts[1, 1, 2]  # facing the black-and-white wall from the middle
    dull = contrasts[1, 1, 4]  # facing the plain dark wall
    assert bold > 0.8 and dull < 0.2
    obs = dict(obs, effort=np.zeros(1), seek=np.array([1]))
    seek = task.reward.reward(obs)
    hide = task.reward.reward(dict(obs, seek=np.array([0])))
    assert seek + hide == pytest.approx(1.0)
    s = task.preprocess.sensors(obs)
    assert s.shape == (60,) and s[-2:].tolist() == [0.0, 1.0]
    assert s[50:58].sum() == 1.0 and s[50 + int(obs["position"][2])] == 1.0
    world.close()


def test_visual_search_seeds_reproduce():
    def run(seed: int) -> list[np.ndarray]:
        world = visual_search.VisualSearchWorld()
        obs = world.reset(seed=seed)
        out = [obs["image"]]
        for step in ([1, 0], [0, 1], [-1, -1]):
            obs = world.step(command(step))
            out += [obs["xyz"], obs["image"]]
        world.close()
        return out

    a = run(5)
    assert all(np.array_equal(x, y) for x, y in zip(a, run(5), strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, run(6), strict=True))


def test_pacer_holds_each_publish_one_period_after_the_last():
    import threading
    import time

    from world_procs.nodes.pacer import Pacer, control_period

    assert control_period(arm3d.Arm3DWorld(), "arm3d") == arm3d.CONTROL_TIMESTEP
    with pytest.raises(ValueError, match="control_timestep.*'grid1d'"):
        control_period(make("grid1d").world, "grid1d")
    pacer = Pacer(0.05, threading.Lock())
    sent: list[float] = []
    done = threading.Event()
    t0 = time.monotonic()
    for k in range(4):
        pacer.publish(lambda k=k: (sent.append(time.monotonic() - t0), k == 3 and done.set()))
        time.sleep(0.005)
    assert done.wait(2.0)
    assert sent[0] < 0.02  # the first goes out at once
    for k, t in enumerate(sent):  # then one per period, never early, not in a burst
        assert t >= k * 0.05 - 0.002, sent


def test_render_writes_a_gif_of_frames_that_change(tmp_path):
    from PIL import Image

    from launch.bench.render import render_gif

    result = render_gif("handeye", tmp_path / "he.gif", steps=6, size=64)
    assert result["frames"] == 6 and 0 < result["bytes"] < 1_000_000
    with Image.open(result["gif"]) as gif:
        assert gif.n_frames == 6 and gif.size == (128, 64)  # the view, and the eye beside it
        frames = []
        for i in (0, 5):
            gif.seek(i)
            frames.append(np.asarray(gif.convert("RGB"), dtype=np.int16))
    assert np.abs(frames[0] - frames[1]).max() > 0  # the arm moved
    with pytest.raises(ValueError, match="not a MuJoCo world"):
        render_gif("grid1d", tmp_path / "g.gif", steps=2)


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_becca_run_wall_clock_keeps_the_control_rate():
    args = ["run", "arm3d", "--agent", "random", "--steps", "12", "--wall-clock", "--json"]
    result = summary(becca([*args, "--no-progress"]))
    assert result["rewards_received"] == 12
    # 0.3 s of simulated time per step: 12 steps in 11 periods, about 3.6 steps/s, not hundreds
    assert 3.0 < result["steps_per_s"] < 4.0, result["steps_per_s"]


def test_visual_search_oracle_hides_and_seeks():
    task = make("visual_search")
    world = visual_search.VisualSearchWorld(switch_steps=10)
    obs = world.reset(seed=4)
    by_mode: dict[int, list[float]] = {0: [], 1: []}
    for k in range(40):
        if k % 10 >= 4:  # a few steps to get there after each switch
            by_mode[int(obs["seek"][0])].append(task.reward.reward(obs))
        obs = world.step(task.preprocess.command(task.oracle(obs)))
    assert np.mean(by_mode[0]) > 0.9 and np.mean(by_mode[1]) > 0.9, by_mode
    world.close()

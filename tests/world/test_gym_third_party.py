"""Observation spaces that real environments use: MiniGrid's Dict (a symbolic view, a direction, a
mission text), image Boxes (CarRacing, Atari), and the extras' environments passing the checks
and running end to end over the bus with the in-process loop's reward digest."""

from __future__ import annotations

import importlib.util
import json
import logging
import os
import subprocess

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the Gymnasium bridge needs gymnasium")
from gymnasium import spaces  # noqa: E402
from mujoco_runs import BECCA, ROOT  # noqa: E402

from agent_proc.agents import make_agent  # noqa: E402
from launch.bench.suite import reward_digest  # noqa: E402
from world_procs.check import check_task  # noqa: E402
from world_procs.gym import ObsMapping, is_image  # noqa: E402
from world_procs.inprocess import rollout  # noqa: E402
from world_procs.lattice.retina import retina_sensors  # noqa: E402
from world_procs.registry import make  # noqa: E402

MINIGRID = "gym:minigrid:MiniGrid-Empty-5x5-v0"


def needs(module: str, extra: str) -> pytest.MarkDecorator:
    """Skips a test whose environment package (a becca extra) is not installed."""
    missing = importlib.util.find_spec(module) is None
    return pytest.mark.skipif(missing, reason=f"needs {module}: uv sync --extra {extra}")


def test_an_image_box_becomes_the_retina_s_channels_and_travels_as_uint8():
    space = spaces.Dict(
        {"pixels": spaces.Box(0, 255, (32, 48, 3), np.uint8), "speed": spaces.Discrete(3)}
    )
    m = ObsMapping(space)
    assert m.images["pixels"].shape == (32, 48, 3) and m.images["pixels"].dtype == "uint8"
    assert m.size == 1 and m.n_sensors == 50 + 3
    assert m.sensor_names[0] == "pixels.on_0_0"
    frame = np.random.default_rng(0).integers(0, 256, (32, 48, 3), dtype=np.uint8)
    arrays = m.arrays({"pixels": frame, "speed": 2})
    assert arrays["pixels"].dtype == np.uint8 and list(arrays["obs"]) == [2.0]
    s = m.sensors(arrays, 0.0)
    np.testing.assert_array_equal(s[:50], retina_sensors(frame))
    np.testing.assert_array_equal(s[50:], [0, 0, 1, 0])
    whole = ObsMapping(spaces.Box(0, 255, (84, 84), np.uint8))  # a gray frame, the whole space
    assert list(whole.images) == ["image"] and whole.size == 0
    assert not is_image(spaces.Box(0, 255, (7, 7, 3), np.uint8))  # under the retina's 10 pixels
    assert not is_image(spaces.Box(0.0, 1.0, (32, 32, 3), np.float32))  # not uint8


def test_a_box_of_category_indices_is_one_hot_per_element():
    space = spaces.Dict({"grid": spaces.Box(0, 255, (1, 2, 2), np.uint8)})
    m = ObsMapping(
        space,
        categories={"grid": [("empty", "wall", "goal"), ("off", "on")]},
        channels=("object", "light"),
    )
    assert m.n_sensors == 2 * (3 + 2)
    assert m.sensor_names[:4] == [
        "grid[0,0].object=empty",
        "grid[0,0].object=wall",
        "grid[0,0].object=goal",
        "grid[0,0].light=off",
    ]
    cells = np.array([[[2, 1], [1, 0]]], dtype=np.uint8)
    s = m.sensors(m.arrays({"grid": cells}), 1.0)
    np.testing.assert_array_equal(s, [0, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1])


@needs("minigrid", "minigrid")
def test_minigrid_s_view_is_categories_and_its_mission_is_dropped_with_a_log_line(caplog):
    with caplog.at_level(logging.INFO, logger="world_procs.gym.spaces"):
        task = make(MINIGRID)
        iface = task.interface()
    assert any(
        "dropped" in r.getMessage() and "mission (MissionSpace)" in r.getMessage()
        for r in caplog.records
    )
    assert iface.n_sensors == 4 + 7 * 7 * (11 + 6 + 3) + 1  # direction, the view, episode_start
    assert "image[5,4].object=goal" in iface.sensor_names  # view cells are [x, y]
    assert iface.action_names == ("left", "right", "forward", "pickup", "drop", "toggle", "done")
    obs = task.world.reset(seed=0)
    s = task.preprocess.sensors(obs)
    assert s.sum() == 1 + 7 * 7 * 3 + 1  # one direction, three categories per cell, the flag
    on = {name for name, v in zip(iface.sensor_names, s, strict=True) if v}
    assert {"image[3,6].object=empty", "image[5,4].object=goal", "image[0,0].object=wall"} <= on
    idle = task.preprocess.command(np.zeros(iface.n_actions))
    assert int(idle["action"][0]) == 6  # no channel on: `done`, MiniGrid's no-op
    task.close()


@pytest.mark.parametrize(
    ("task", "module", "extra"),
    [
        (MINIGRID, "minigrid", "minigrid"),
        ("gym:LunarLander-v3", "Box2D", "box2d"),
        ("gym:CarRacing-v3", "Box2D", "box2d"),
        ("gym:ale_py:ALE/Pong-v5", "ale_py", "atari"),
    ],
    ids=["MiniGrid", "LunarLander", "CarRacing", "Pong"],
)
def test_the_extras_environments_pass_the_conformance_checks(task, module, extra):
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"needs {module}: uv sync --extra {extra}")
    assert check_task(task, seed=1, steps=24) > 0


@needs("minigrid", "minigrid")
@pytest.mark.slow
def test_minigrid_runs_over_the_bus_with_the_in_process_reward_digest(tmp_path):
    steps = 300
    r = subprocess.run(
        [*BECCA, "run", MINIGRID, "--steps", str(steps), "--seed", "2", "--json"]
        + ["--no-progress", "--quiet", "--save", str(tmp_path / "agent.becca")],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["task"] == MINIGRID and summary["rewards_received"] == steps
    assert not any(any(c.values()) for c in summary["rejected"].values())
    with make(MINIGRID) as task:
        task.world  # noqa: B018 - made first, as the suite's reference run does
        agent = make_agent("becca", task.interface(), seed=2)
        rewards = rollout(task, steps, 2, agent=agent)
    assert rewards.max() > 0, "BECCA should reach the goal in 300 steps of Empty-5x5"
    assert summary["reward_digest"] == reward_digest(rewards)

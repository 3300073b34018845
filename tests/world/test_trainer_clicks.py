"""The trainer's pure parts: click validation, rate limit, decay, the reward source, scripts."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from world_procs.trainer.clicks import (
    BURST,
    CLICK_STEPS,
    DECAY,
    QUEUE_MAX,
    RATE_PER_S,
    ClickQueue,
    ClickRejected,
    HumanSignal,
    RateLimiter,
    parse_message,
)
from world_procs.trainer.script import ScriptError, load_script
from world_procs.trainer.source import TrainerSource, TrainerView


class Clock:
    """A hand-moved clock for the rate limiter."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("garbage", "bad_json"),
        ('["reward"]', "bad_message"),
        ('{"action": "reward", "step": 3}', "bad_message"),
        ('{"action": "explode"}', "bad_action"),
        ('{"action": 1}', "bad_action"),
        ('{"action": "reward"}' + " " * 64, "too_long"),
        (b'{"action": "reward"}', "not_text"),
    ],
)
def test_only_the_two_actions_pass(text, reason):
    with pytest.raises(ClickRejected) as e:
        parse_message(text)
    assert e.value.reason == reason
    queue = ClickQueue()
    with pytest.raises(ClickRejected):
        queue.submit_message(text, "page")
    assert queue.rejected == {reason: 1} and queue.drain() == []


def test_valid_messages_queue_clicks_in_order():
    queue = ClickQueue()
    for action in ("reward", "punish"):
        assert queue.submit_message(f'{{"action": "{action}"}}', "page").action == action
    assert [c.action for c in queue.drain()] == ["reward", "punish"]
    assert queue.drain() == []


def test_rate_limit_allows_a_burst_then_the_rate():
    clock = Clock()
    queue = ClickQueue(RateLimiter(clock=clock))
    for _ in range(BURST):
        queue.submit("reward", "page")
    with pytest.raises(ClickRejected, match="rate_limited"):
        queue.submit("reward", "page")
    clock.t += 1.0 / RATE_PER_S
    queue.submit("punish", "page")  # one token came back
    with pytest.raises(ClickRejected, match="rate_limited"):
        queue.submit("punish", "page")
    assert queue.rejected == {"rate_limited": 2}
    queue.submit("reward", "script", limited=False)  # a script's schedule is not limited
    assert len(queue.drain()) == BURST + 2


def test_queue_is_bounded():
    queue = ClickQueue()
    for _ in range(QUEUE_MAX):
        queue.submit("reward", "script", limited=False)
    with pytest.raises(ClickRejected, match="queue_full"):
        queue.submit("reward", "script", limited=False)


def test_concurrent_clicks_are_all_counted():
    queue = ClickQueue(RateLimiter(rate_per_s=0.0, burst=QUEUE_MAX))
    refused = []

    def click() -> None:
        for _ in range(10):
            try:
                queue.submit("reward", "page")
            except ClickRejected as e:
                refused.append(e.reason)

    threads = [threading.Thread(target=click) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(queue.drain()) == QUEUE_MAX and len(refused) == 40 - QUEUE_MAX


def test_a_click_fades_over_its_steps_and_clicks_add_up():
    human = HumanSignal()
    values = [human.step(0, [])]
    values.append(human.step(1, queued("reward")))
    values += [human.step(k, []) for k in range(2, 6)]
    assert values == [0.0, 1.0, DECAY, DECAY**2, 0.0, 0.0]
    assert CLICK_STEPS == 3
    both = human.step(6, queued("reward", "punish"))
    assert both == 0.0 and human.step(7, queued("reward")) == 1.0
    assert [(a.action, a.step) for a in human.applied][-2:] == [("punish", 6), ("reward", 7)]
    assert human.counts == {"reward": 3, "punish": 1}


def queued(*actions):
    queue = ClickQueue()
    for a in actions:
        queue.submit(a, "script", limited=False)
    return queue.drain()


def obs_at(position: int) -> dict[str, np.ndarray]:
    return {"position": np.array([position]), "effort": np.array([0.0])}


def test_source_adds_clicks_to_the_world_reward_and_clips():
    queue, view = ClickQueue(), TrainerView("arm1d", 0.5, True)
    source = TrainerSource(queue, view)
    assert source.reward(0, obs_at(3), 0.25) == 0.25
    queue.submit("reward", "page")
    assert source.reward(1, obs_at(3), 0.75) == 1.0  # 1.75 clipped
    assert source.reward(2, obs_at(3), -0.25) == pytest.approx(0.25)
    queue.submit("punish", "page")
    assert source.reward(3, obs_at(3), -0.5) == -1.0  # -1.5 + 0.25 clipped
    version, state = view.snapshot()
    assert state["reward_step"] == 3 and state["recent"] == [0.25, 1.0, 0.25, -1.0]
    assert [c["step"] for c in state["clicks"]] == [1, 3] and version == 4


def test_source_without_world_reward_is_the_clicks_alone():
    queue = ClickQueue()
    source = TrainerSource(queue, TrainerView("arm1d", 0.5, False), world_reward=False)
    assert source.reward(0, obs_at(3), 1.0) == 0.0
    queue.submit("punish", "page")
    assert source.reward(1, obs_at(3), 1.0) == -1.0


def test_observe_shows_small_arrays_by_value_and_large_by_shape():
    view = TrainerView("x", 0.5, True)
    TrainerSource(ClickQueue(), view).observe(
        4, {"angle": np.array([0.123456]), "image": np.zeros((8, 8))}
    )
    _, state = view.snapshot()
    assert state["step"] == 4 and state["obs"] == {"angle": [0.1235], "image": "float64[8, 8]"}


def write(tmp_path, text: str):
    path = tmp_path / "script.toml"
    path.write_text(text)
    return path


def test_script_clicks_by_step_and_rule(tmp_path):
    script = load_script(
        write(
            tmp_path,
            '[[click]]\nstep = 2\naction = "punish"\n'
            '[rule]\nobservation = "position"\nequals = 1\nevery = 2\n',
        )
    )
    assert script.actions(0, obs_at(1)) == ["reward"]
    assert script.actions(1, obs_at(1)) == []  # the rule skips odd steps
    assert script.actions(2, obs_at(3)) == ["punish", "punish"]


def test_script_rule_shapes_and_tallies_the_last_quarter(tmp_path):
    script = load_script(write(tmp_path, '[rule]\nobservation = "position"\nequals = 1\n'))
    queue = ClickQueue()
    source = TrainerSource(queue, TrainerView("arm1d", 0, False), script, False, lambda: 8)
    rewards = [source.reward(k, obs_at(1 if k in (0, 6, 7) else 2), None) for k in range(8)]
    assert rewards[0] == 1.0 and rewards[1] == -1.0 + DECAY
    assert source.stats()["trainer_rule_held_last_quarter"] == 1.0  # steps 6 and 7
    assert source.stats()["trainer_clicks"] == {"reward": 3, "punish": 5}


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "nothing to do"),
        ("[[click]]\nstep = -1\naction = 'reward'\n", "step must be a whole number >= 0"),
        ("[[click]]\nstep = 1\naction = 'cheer'\n", "bad_action"),
        ("[[click]]\nstep = 1\n", "expected step = N and action"),
        ("[rule]\nequals = 1\n", 'needs observation = "NAME"'),
        ("[rule]\nobservation = 'position'\nequals = 'three'\n", "equals = a number"),
        ("[rule]\nobservation = 'position'\nequals = 1\nevery = 0\n", "every must be"),
        ("[rule]\nobservation = 'position'\nequals = 1\nsometimes = 1\n", "unknown keys"),
        ("[clicks]\n", "unknown top-level keys"),
        ("not toml = = ", "not valid TOML"),
    ],
)
def test_bad_scripts_are_refused_with_the_reason(tmp_path, text, match):
    with pytest.raises(ScriptError, match=match):
        load_script(write(tmp_path, text))


def test_script_rule_must_name_an_observation_of_the_task(tmp_path):
    from world_procs.registry import make

    spec = dict(make("grid1d").world.obs_spec)
    script = load_script(write(tmp_path, "[rule]\nobservation = 'angle'\nequals = 1\n"))
    with pytest.raises(ScriptError, match="'angle' is not an observation of the task"):
        script.check(spec, "s.toml")
    bad_index = load_script(
        write(tmp_path, "[rule]\nobservation = 'position'\nequals = 1\nindex = 5\n")
    )
    with pytest.raises(ScriptError, match="index 5 is outside"):
        bad_index.check(spec, "s.toml")


def test_a_camera_frame_is_sent_as_a_png_the_page_can_show():
    import base64
    import io

    from PIL import Image

    view = TrainerView("handeye", 0.5, True)
    frame = np.random.default_rng(0).integers(0, 256, (6, 5, 3), dtype=np.uint8)
    TrainerSource(ClickQueue(), view).observe(2, {"image": frame, "effort": np.array([0.0])})
    _, state = view.snapshot()
    head, data = state["frame"].split(",", 1)
    assert head == "data:image/png;base64"
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(base64.b64decode(data)))), frame)
    assert state["obs"]["image"] == "uint8[6, 5, 3]"
    view.update(step=3)  # no new frame: the same one stays
    assert view.snapshot()[1]["frame"] == state["frame"]

import numpy as np

from agent_proc.model import Model
from agent_proc.params import AgentParams

N = 6


def _vec(*pairs):
    v = np.zeros(N)
    for i, x in pairs:
        v[i] = x
    return v


def test_same_experience_counts_up_and_new_cause_makes_new_entry():
    model = Model(N, AgentParams())
    context, effect = _vec((0, 1.0), (1, 0.3)), _vec((2, 1.0))
    assert model.train(context, 4, effect, 0.0, N) == 0
    assert model.train(context * 0.9, 4, effect, 0.0, N) == 0  # same direction: same entry
    assert model.count[0] == 2.0
    assert model.train(context, 5, effect, 0.0, N) == 1  # different cause
    assert model.train(_vec((3, 1.0)), 4, effect, 0.0, N) == 2  # orthogonal context
    assert model.size == 3


def test_effect_moves_toward_observation_at_decreasing_rate():
    model = Model(N, AgentParams())
    context = _vec((0, 1.0))
    model.train(context, 4, _vec((2, 1.0)), 0.0, N)
    model.train(context, 4, _vec((3, 1.0)), 0.0, N)
    rate = 0.9 / 2 + 0.1
    np.testing.assert_allclose(model.effects[2:4, 0], [1 - rate, rate])


def test_reward_value_is_trace_discounted_credit():
    params = AgentParams(reward_trace_length=3, reward_trace_decay=0.5)
    model = Model(N, params)
    model.train(_vec((0, 1.0)), 4, _vec((1, 1.0)), 1.0, N)  # entry 0, reward 1 at age 0
    model.train(_vec((1, 1.0)), 4, _vec((2, 1.0)), 0.0, N)  # entry 1
    assert model.value[0] == 1.0  # credit not yet known: the reward that came with the effect
    model.train(_vec((2, 1.0)), 4, _vec((3, 1.0)), -1.0, N)  # entry 2: now entry 0 is credited
    expected = (1.0 * 1 + 0.0 * 0.5 - 1.0 * 0.25) / 1.75
    np.testing.assert_allclose(model.value[0], expected)  # rate 1 at count 1
    assert model.value[1] == 0.0
    assert model.value[2] == -1.0


def test_reward_value_of_a_visited_entry_tracks_reward():
    params = AgentParams(reward_trace_length=1)
    model = Model(N, params)
    for _ in range(50):
        model.train(_vec((0, 1.0)), 4, _vec((1, 1.0)), 0.5, N)
    np.testing.assert_allclose(model.value[0], 0.5)
    for _ in range(50):
        model.train(_vec((0, 1.0)), 4, _vec((1, 1.0)), -0.5, N)
    assert model.value[0] < -0.49


def test_cleaning_bounds_the_table():
    params = AgentParams(max_entries=32, clean_fraction=0.5)
    model = Model(N + 40, params)
    rng = np.random.default_rng(0)
    for _ in range(500):
        model.train(rng.random(N + 40), int(rng.integers(N)), np.zeros(N + 40), 0.0, N + 40)
        assert model.size < 32
    assert model.cause.shape[0] <= 32
    assert (model.trace_entries < model.size).all()


def test_match_ranks_by_angle():
    model = Model(N, AgentParams())
    model.train(_vec((0, 1.0)), 4, np.zeros(N), 0.0, N)
    model.train(_vec((1, 1.0)), 4, np.zeros(N), 0.0, N)
    assert model.candidates(0).tolist() == [0] and model.candidates(1).tolist() == [1]
    sims = model.match(_vec((0, 1.0), (1, 0.2)), N, np.array([0, 1]))
    assert sims[0] > 0.8 > 0.2 > sims[1] > 0.0


def test_training_with_a_prediction_matches_training_without():
    rng = np.random.default_rng(1)
    n = N + 10
    plain, reused = Model(n, AgentParams()), Model(n, AgentParams())
    for _ in range(300):
        context = rng.random(n) * (rng.random(n) < 0.4)
        context[int(rng.integers(n))] = 1.0
        cause, effect, reward = int(rng.integers(4)), rng.random(n), float(rng.uniform(-1, 1))
        prediction = reused.predict(context, n)
        assert prediction.head == int(np.argmax(context))
        assert plain.train(context, cause, effect, reward, n) == reused.train(
            context, cause, effect, reward, n, prediction
        )
    for name in ("contexts", "effects", "count", "value", "cause", "head"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(reused, name))


def test_a_stale_prediction_is_not_reused():
    model = Model(N, AgentParams())
    context = _vec((0, 1.0))
    stale = model.predict(context, N)  # made while the table is empty
    model.train(context, 4, _vec((1, 1.0)), 0.0, N)
    assert model.train(context, 4, _vec((1, 1.0)), 0.0, N, stale) == 0  # found, not re-added
    assert model.size == 1

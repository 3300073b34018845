import numpy as np
import pytest

from agent_proc.model import Model
from agent_proc.params import AgentParams

CAUSES = 3  # two actions and no action


def _model(situations=4, **params):
    model = Model(CAUSES, AgentParams(**params))
    for _ in range(situations):
        model.add_situation()
    return model


def test_the_same_experience_counts_up_and_a_new_effect_makes_a_new_entry():
    model = _model()
    first = model.record(0, 1, 0.5, 2)
    assert model.record(0, 1, 0.5, 2) == first
    other = model.record(0, 1, -0.5, 3)
    assert other != first and model.size == 2
    assert model.count[0, 1] == 3
    assert model.reward_sum[0, 1] / model.count[0, 1] == pytest.approx(0.5 / 3)


def test_a_cause_with_several_effects_is_predicted_by_their_frequencies():
    model = _model()
    for effect in [1] * 6 + [2] * 3 + [3]:
        model.record(0, 0, 0.0, effect)
    model.record(0, 1, 0.0, 3)
    effects, probability = model.predict(0, 0)
    got = dict(zip(effects.tolist(), probability.tolist(), strict=True))
    assert got == pytest.approx({1: 0.6, 2: 0.3, 3: 0.1})
    assert model.predict(0, 1)[1].tolist() == [1.0]
    assert model.predict(0, 2)[0].size == 0  # never tried


def test_a_full_table_forgets_its_rarest_entries_and_keeps_mean_rewards():
    model = _model(situations=40, max_entries=16, clean_fraction=0.5)
    for _ in range(5):
        model.record(0, 0, 1.0, 1)  # a frequent entry
    for s in range(1, 30):
        model.record(s, 1, -1.0, s + 1)
    assert model.size <= 16
    assert model.count[0, 0] == 5 and model.reward_sum[0, 0] == 5.0
    total = np.bincount(
        model.source[: model.size], weights=model.weight[: model.size], minlength=40 * CAUSES
    )
    np.testing.assert_array_equal(total.reshape(40, CAUSES), model.count[:40])


def test_forgetting_situations_renumbers_entries_and_drops_those_touching_them():
    model = _model(situations=4)
    model.record(0, 0, 1.0, 1)
    model.record(1, 1, 0.5, 3)
    model.record(2, 2, -1.0, 3)
    model.record(3, 0, 0.25, 3)
    remap = np.array([-1, 0, -1, 1])  # forget 0 and 2
    model.keep_situations(remap)
    assert model.n_situations == 2 and model.size == 2
    assert model.predict(0, 1)[0].tolist() == [1]  # 1 -> 3 became 0 -> 1
    assert model.count[0, 1] == 1 and model.reward_sum[1, 0] == 0.25
    assert model.record(0, 1, 0.5, 1) == 0  # the entry is found
    assert model.size == 2 and model.predict(0, 1)[1].tolist() == [1.0]


def test_state_round_trip_is_exact():
    model = _model()
    rng = np.random.default_rng(1)
    for _ in range(200):
        model.record(
            int(rng.integers(4)),
            int(rng.integers(CAUSES)),
            rng.uniform(-1, 1),
            int(rng.integers(4)),
        )
    copy = Model(CAUSES, AgentParams())
    copy.load_state(model.state())
    for name in ("source", "effect", "weight"):
        np.testing.assert_array_equal(
            getattr(copy, name)[: copy.size], getattr(model, name)[: model.size]
        )
    np.testing.assert_array_equal(copy.count[:4], model.count[:4])
    for s in range(4):
        for c in range(CAUSES):
            for a, b in zip(copy.predict(s, c), model.predict(s, c), strict=True):
                np.testing.assert_array_equal(a, b)


def test_a_situation_branches_once_some_cause_there_has_had_two_effects():
    rng = np.random.default_rng(0)
    model = Model(3, AgentParams(max_entries=64))
    for _ in range(12):
        model.add_situation()
    for _ in range(400):  # causes 0 and 1 always lead to one place; cause 2 of even rows slips
        # (64 entries at most: the table fills and forgets its rarest entries as it goes)
        s, c = int(rng.integers(12)), int(rng.integers(3))
        effect = (s + 1 + (c == 2 and s % 2 == 0) * int(rng.integers(3))) % 12
        model.record(s, c, 0.0, effect)

    def from_scratch():
        pairs = model.source[: model.size]
        effects_per_pair = np.bincount(pairs, minlength=12 * 3).reshape(12, 3)
        return (effects_per_pair > 1).any(axis=1).tolist()

    assert model.branches().tolist() == from_scratch()
    assert model.branches().tolist() == [s % 2 == 0 for s in range(12)]
    assert [bool(model.branches(s)) for s in range(12)] == from_scratch()
    remap = np.arange(12) - (np.arange(12) > 4)
    remap[4] = -1
    model.keep_situations(remap)  # situation 4 forgotten
    assert model.branches().tolist() == from_scratch()[:11]


def test_a_pairs_prediction_follows_a_second_effect_and_a_cleaning_that_forgets_it():
    model = _model(situations=70, max_entries=16, clean_fraction=0.5)  # rows grow past 64
    assert model.predict(69, 0)[0].size == 0  # never tried
    for _ in range(3):
        model.record(69, 0, 0.0, 2)
    assert model.predict(69, 0)[0].tolist() == [2]
    model.record(69, 0, 0.0, 3)
    assert model.predict(69, 0)[0].size == 2
    effects, probability = model.predict(69, 0)
    assert effects.tolist() == [2, 3] and probability.tolist() == [0.75, 0.25]
    for s in range(14):  # fill the table: cleaning keeps the 8 heaviest entries
        for _ in range(2):
            model.record(s, 1, 0.0, s + 1)
    model.record(20, 1, 0.0, 5)
    assert model.size <= 16 and model.predict(69, 0)[0].tolist() == [2]  # its rare one forgotten
    assert model.predict(69, 0)[1].tolist() == [1.0]

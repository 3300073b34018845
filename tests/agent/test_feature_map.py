import numpy as np
import pytest

from agent_proc.feature_map import FeatureMap
from agent_proc.params import AgentParams

MARGIN = AgentParams().new_feature_margin  # fraction of a right angle


def _two_input_map(params=None):
    fmap = FeatureMap(4, params or AgentParams())
    fmap.add_group(np.array([0, 1]))
    return fmap


def _step(fmap, x, n=4):
    out = np.zeros(fmap.params.max_features)
    created = fmap.step(np.asarray(x, dtype=float), n, out)
    return created, out[: fmap.n_features]


def _at_angle(fraction, size=1.0):
    """A 2-input group vector at `fraction` of a right angle from input 0, plus zeros."""
    theta = fraction * np.pi / 2
    return np.array([np.cos(theta) * size, np.sin(theta) * size, 0.0, 0.0])


def test_first_input_becomes_unit_feature():
    fmap = _two_input_map()
    created, out = _step(fmap, [0.6, 0.0, 1.0, 1.0])
    assert created == [(0, 0)]
    np.testing.assert_allclose(out, [np.sqrt(0.6)])
    np.testing.assert_allclose(fmap.weights[0], [1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize(("fraction", "expected"), [(MARGIN - 0.01, 1), (MARGIN + 0.01, 2)])
def test_new_feature_appears_exactly_when_angle_passes_margin(fraction, expected):
    fmap = _two_input_map()
    _step(fmap, _at_angle(0.0))
    _step(fmap, _at_angle(fraction))
    assert fmap.n_features == expected


def test_small_inputs_make_no_feature():
    fmap = _two_input_map()
    _step(fmap, _at_angle(0.5, size=AgentParams().min_input_size * 0.9))
    assert fmap.n_features == 0
    _step(fmap, _at_angle(0.5, size=AgentParams().min_input_size * 1.1))
    assert fmap.n_features == 1


def test_winner_take_all_leaves_one_feature_per_group():
    fmap = FeatureMap(6, AgentParams())
    fmap.add_group(np.array([0, 1, 2]))
    fmap.add_group(np.array([3, 4]))
    for x in ([1, 0, 0, 1, 0, 0], [0, 1, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0], [1, 1, 1, 0, 0, 0]):
        _step(fmap, x, 6)
    assert fmap.n_features == 6
    created, out = _step(fmap, [0.9, 0.8, 0.5, 0.3, 0.7, 0.0], 6)
    assert created == []
    group_of = fmap.feature_group[:6]
    for g in (0, 1):
        active = np.flatnonzero((out > 0) & (group_of == g))
        assert active.size == 1
    assert 0 <= out.min() and out.max() <= 1
    # by angle, the combined feature [1,1,1]/sqrt(3) is nearest in group 0 (though [1,0,0]
    # has the largest single input), and [0, 1] (feature 3) in group 1
    assert out[5] > 0 and out[3] > 0 and out[[0, 1, 2, 4]].sum() == 0
    np.testing.assert_allclose(out[5], np.sqrt((0.9 + 0.8 + 0.5) / 3))


def test_vote_is_one_when_all_inputs_of_feature_are_on():
    fmap = _two_input_map()
    _step(fmap, [1.0, 1.0, 0.0, 0.0])
    _, out = _step(fmap, [1.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(out, [1.0])


def test_feature_budget_is_respected():
    fmap = _two_input_map(AgentParams(max_features=1))
    _step(fmap, _at_angle(0.0))
    _step(fmap, _at_angle(1.0))
    assert fmap.n_features == 1


def test_an_input_met_before_gets_the_activity_a_fresh_mapping_gives():
    """Inputs repeat (a lattice's cells): their remembered activity must stay what mapping them
    afresh gives, while features and groups are made between the repeats."""
    rng = np.random.default_rng(0)
    fmap = FeatureMap(6, AgentParams(max_features=12))
    fmap.add_group(np.array([0, 1, 2]))
    inputs = [rng.integers(0, 2, 6).astype(float) * rng.choice([0.5, 1.0]) for _ in range(8)]
    hits = 0
    for k in range(200):
        if k == 60:
            fmap.add_group(np.array([3, 4, 5]))
        x = inputs[rng.integers(len(inputs))]
        hits += x.tobytes() in fmap._remembered
        fresh = FeatureMap(6, fmap.params)
        fresh.load_state(fmap.state())
        created, out = _step(fmap, x, n=6)
        fresh_created, fresh_out = _step(fresh, x, n=6)
        assert created == fresh_created
        np.testing.assert_array_equal(out, fresh_out)
    assert hits > 150 and fmap.n_groups == 2 and fmap.n_features > 2

import numpy as np

from agent_proc.deliberation import Deliberation
from agent_proc.model import Model
from agent_proc.params import AgentParams

N_ACTIONS = 2
NONE = N_ACTIONS


def test_the_cause_of_highest_value_is_chosen():
    d = Deliberation(N_ACTIONS, 3, 8)
    rng = np.random.default_rng(0)
    assert d.choose(np.array([0.1, 0.7, 0.2]), rng) == 1
    assert d.choose(np.array([0.1, 0.2, 0.7]), rng) == NONE  # not acting can be best
    assert d.chosen == NONE


def test_ties_are_broken_at_random_by_the_agents_generator():
    picks = {
        Deliberation(N_ACTIONS, 3, 8).choose(np.zeros(3), np.random.default_rng(seed))
        for seed in range(40)
    }
    assert picks == {0, 1, NONE}
    a = [Deliberation(N_ACTIONS, 3, 8).choose(np.zeros(3), np.random.default_rng(5)) for _ in "ab"]
    assert a[0] == a[1]


def test_a_tied_choice_is_kept_for_about_tie_persistence_steps():
    d = Deliberation(N_ACTIONS, 3, 8, tie_tolerance=1e-3, tie_persistence=20.0)
    rng = np.random.default_rng(0)
    picks = np.array([d.choose(np.array([0.5, 0.5004, 0.1]), rng) for _ in range(4000)])
    assert set(picks.tolist()) == {0, 1}  # within the tolerance both count, never the worse
    runs = np.count_nonzero(np.diff(picks)) + 1
    # a redraw every 20 steps on average picks the other cause half the time: runs of ~40
    assert 25 < picks.size / runs < 65


def test_a_kept_choice_gives_way_when_it_is_no_longer_among_the_best():
    d = Deliberation(N_ACTIONS, 3, 8, tie_tolerance=1e-3, tie_persistence=1e9)
    rng = np.random.default_rng(1)
    first = d.choose(np.zeros(3), rng)
    assert all(d.choose(np.zeros(3), rng) == first for _ in range(50))
    q = np.zeros(3)
    q[first] = -0.01
    assert d.choose(q, rng) != first
    assert d.choose(np.array([0.0, 0.0, 0.002]), rng) == NONE  # beyond the tolerance: no tie


def test_goals_are_the_sensed_features_the_chosen_cause_is_expected_to_bring():
    model = Model(N_ACTIONS + 1, AgentParams())
    for _ in range(3):
        model.add_situation()
    prototypes = np.eye(3)
    for effect in (1, 1, 1, 2):
        model.record(0, 0, 0.0, effect)
    model.record(0, 1, 0.0, 0)
    d = Deliberation(N_ACTIONS, 3, 8)
    d.set_goals(model, 0, 0, prototypes)
    np.testing.assert_allclose(d.goals, [0.0, 0.75, 0.25, 0, 0, 0, 0, 0])
    d.set_goals(model, 0, NONE, prototypes)  # never tried: nothing expected
    np.testing.assert_array_equal(d.goals, 0.0)


def test_ties_among_untried_causes_are_drawn_afresh():
    d = Deliberation(N_ACTIONS, 3, 8, tie_tolerance=1e-3, tie_persistence=1e9)
    rng = np.random.default_rng(2)
    untried = np.zeros(3, dtype=bool)
    picks = {d.choose(np.zeros(3), rng, untried) for _ in range(60)}
    assert picks == {0, 1, NONE}  # optimism's ties: a fresh draw each time
    tried = np.ones(3, dtype=bool)
    first = d.choose(np.zeros(3), rng, tried)
    assert all(d.choose(np.zeros(3), rng, tried) == first for _ in range(50))

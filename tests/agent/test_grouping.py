import numpy as np

from agent_proc.grouping import Grouper
from agent_proc.params import AgentParams


def _run(grouper, inputs, allow=True):
    groups = []
    for x in inputs:
        g = grouper.update(x, allow_new_group=allow)
        if g is not None:
            groups.append(g.tolist())
    return groups


def test_planted_coactive_inputs_form_exactly_their_group():
    rng = np.random.default_rng(1)
    n, steps = 10, 8000
    x = (rng.random((steps, n)) < 0.1).astype(float)  # independent background
    together = rng.random(steps) < 0.3
    x[together] = 0.0  # background never coincides with the planted inputs ...
    x[:, [2, 5, 7]] = together[:, None].astype(float)  # ... which are always on together
    grouper = Grouper(n, n + 4, AgentParams())
    groups = _run(grouper, x)
    assert groups, "no group formed from strongly co-active inputs"
    assert groups[0] == [2, 5, 7]
    assert grouper.memberships[[2, 5, 7]].tolist() == [1.0, 1.0, 1.0]
    assert grouper.memberships[[0, 1, 3, 4, 6, 8, 9]].sum() == 0.0


def test_coactivity_is_asymmetric_and_ignores_coinactivity():
    # A is on whenever B is on, but B is on only a fifth of the times A is.
    rng = np.random.default_rng(2)
    steps = 20000
    a_on = rng.random(steps) < 0.8
    b_on = a_on & (rng.random(steps) < 0.25)
    x = np.stack([a_on, b_on, np.zeros(steps)], axis=1).astype(float)
    grouper = Grouper(3, 3, AgentParams(new_group_threshold=1.0))
    _run(grouper, x, allow=False)
    c = grouper.coactivity
    assert c[1, 0] > 0.6  # when B is on, A is on
    assert c[0, 1] < 0.3  # when A is on, B is on only a quarter of the time
    assert c[1, 0] > 2 * c[0, 1]
    assert c[2, 0] == 0.0 and c[0, 2] == 0.0  # never-active input: co-inactivity never counts


def test_group_discount_makes_later_groups_harder():
    grouper = Grouper(4, 6, AgentParams())
    for _ in range(3):
        grouper.add_membership(np.array([0]))
    always = np.array([1.0, 1.0, 1.0, 0.0])
    for _ in range(20000):
        grouper.update(always, allow_new_group=False)
    # all three always on together, but input 0 is in three groups already: exp(-1.5) < 0.3
    threshold = AgentParams().new_group_threshold
    assert grouper.coactivity[1, 0] < threshold < grouper.coactivity[1, 2]
    assert grouper.coactivity[1, 0] > 0.15


def test_blocked_pairs_never_regroup_and_ancestry_is_recorded():
    grouper = Grouper(3, 5, AgentParams())
    x = np.array([1.0, 1.0, 0.0])
    groups = _run(grouper, np.tile(x, (8000, 1)))
    assert groups == [[0, 1]]
    q = grouper.add_input(np.array([0, 1]), siblings=np.array([], dtype=np.int64))
    assert q == 3 and grouper.n_inputs == 4
    assert grouper.level[q] == 1
    assert grouper.blocked[q, 0] and grouper.blocked[1, q]
    assert grouper.ancestors[q, [0, 1]].all() and not grouper.ancestors[q, 2]

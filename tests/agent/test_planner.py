import numpy as np
import pytest

from agent_proc import Agent
from agent_proc.model import Model
from agent_proc.params import AgentParams
from agent_proc.planner import Planner

FORWARD, BACK, NONE = 0, 1, 2


def _setup(n_situations, **params):
    p = AgentParams(**params)
    model, planner = Model(3, p), Planner(3, p)
    for s in range(n_situations):
        model.add_situation()
        planner.add_situation(s)
    return model, planner


def _converge(model, planner, n, current=0, sweeps=500):
    for _ in range(sweeps):
        q = planner.plan(model, n, current)
        planner.sweep(model)
    return q


def test_values_link_a_chain_of_transitions_to_a_reward_many_steps_away():
    n = 12
    model, planner = _setup(n)
    for s in range(n - 1):  # every cause of every cell tried: forward, back, stay
        model.record(s, FORWARD, 1.0 if s + 1 == n - 1 else -0.01, s + 1)
        model.record(s, BACK, -0.01, max(s - 1, 0))
        model.record(s, NONE, 0.0, s)
    for cause in (FORWARD, BACK, NONE):
        model.record(n - 1, cause, 0.0, 0)  # the episode starts again
    planner.observe(1.0)
    q = _converge(model, planner, n)
    assert q.argmax() == FORWARD  # eleven steps from the reward
    assert q[FORWARD] > q[NONE] > q[BACK]


def test_a_stochastic_cause_is_valued_by_its_mean_not_its_best_case():
    model, planner = _setup(4)
    for k in range(100):  # a gamble: +1 or -1, half the time each
        model.record(0, FORWARD, 1.0 if k % 2 else -1.0, 1 if k % 2 else 2)
        model.record(0, BACK, 0.3, 3)  # a sure +0.3
    for _ in range(2):  # twice: where chance rules, 0.1 * sqrt(202) tries settle a cause
        model.record(0, NONE, 0.0, 0)
    for s in (1, 2, 3):
        for cause in (FORWARD, BACK, NONE):
            model.record(s, cause, 0.0, 0)
    planner.observe(1.0)
    q = _converge(model, planner, 4)
    assert q.argmax() == BACK
    assert q[BACK] - q[FORWARD] == pytest.approx(0.3, abs=1e-6)


def test_an_untried_cause_is_promised_the_hoped_for_reward_forever():
    model, planner = _setup(2, discount=0.9, optimism_span=10.0)
    assert planner.optimism == pytest.approx(1.0 / (1 - 0.9))  # nothing tried: hope for the best
    planner.observe(0.5)
    assert planner.optimism == pytest.approx(
        1.0 / (1 - 0.9)
    )  # hope is unchanged by a better reward
    for _ in range(20):  # twenty causes tried for the first time, nothing better than 0.5
        planner.observe(-1.0, new_pair=True)
    hope = 0.5 + 0.5 * np.exp(-20 / 10.0)
    assert planner.optimism == pytest.approx(hope / (1 - 0.9))
    model.record(0, FORWARD, -1.0, 1)
    q = _converge(model, planner, 2, sweeps=2)
    assert q[BACK] == q[NONE] == pytest.approx(hope / (1 - 0.9))
    assert q[FORWARD] < q[BACK]
    planner.add_situation(2)
    assert planner.value[2] == pytest.approx(hope / (1 - 0.9))
    planner.observe(0.9)  # a better reward: hope starts afresh from it
    assert planner.optimism == pytest.approx(1.0 / (1 - 0.9))


def test_a_cause_one_unlucky_try_condemned_is_hoped_for_again_where_chance_rules():
    def slippery(retry_scale, visits, slips=True):
        """Situation 0: FORWARD, tried once, slid into the hole (1); BACK is a sure +0.1 that
        sometimes slips back to 0 (`slips`)."""
        model, planner = _setup(3, retry_scale=retry_scale)
        model.record(0, FORWARD, -1.0, 1)
        for k in range(visits - 3):
            model.record(0, BACK, 0.1, 0 if slips and k % 10 == 0 else 2)
        for _ in range(2):
            model.record(0, NONE, 0.0, 0)
        for s in (1, 2):
            for cause in (FORWARD, BACK, NONE):
                model.record(s, cause, 0.0, 0)
        planner.observe(1.0)
        return model, planner, _converge(model, planner, 3)

    _, planner, q = slippery(0.0, 400)  # one try is enough: FORWARD is condemned for good
    assert q.argmax() == BACK and q[FORWARD] < q[BACK]
    model, planner, q = slippery(0.1, 400)  # 400 visits: 0.1 * sqrt(400) = 2 tries each
    assert model.branches().tolist() == [True, False, False]
    assert q.argmax() == FORWARD and q[FORWARD] == pytest.approx(planner.optimism)
    unknown = planner.unknown(np.array([[1.0, 397.0, 2.0]]), np.array([400.0]), np.array([True]))
    assert unknown.tolist() == [[True, False, False]]  # NONE's 2 tries are enough
    _, planner, q = slippery(0.1, 50)  # a situation seldom seen: one try still settles it
    assert q.argmax() == BACK and q[FORWARD] < q[BACK]
    _, planner, q = slippery(0.1, 400, slips=False)  # where nothing slips, one try tells all
    assert q.argmax() == BACK and q[FORWARD] < q[BACK]


def test_retries_stop_for_good_once_a_sensor_is_graded():
    binary, graded = Agent(2, 2, seed=0), Agent(2, 2, seed=0)
    for k in range(20):
        binary.step(np.array([k % 2, 1 - k % 2], dtype=float), 0.0)
        graded.step(np.array([1.0, 0.0]) if k < 10 else np.array([0.5, 0.0]), 0.0)
    assert binary.planner.retries and not graded.planner.retries
    assert not Agent.from_bytes(graded.to_bytes()).planner.retries  # kept through a checkpoint
    assert Agent.from_bytes(binary.to_bytes()).planner.retries
    assert not Agent(2, 2, seed=0, retry_scale=0.0).planner.retries
    blind = Agent(2, 2, seed=0, scalar_bins=0)  # no bins, but a graded sensor all the same
    blind.step(np.array([0.5, 0.0]), 0.0)
    assert not blind.planner.retries


def test_planning_work_per_step_stays_within_its_budget_and_reaches_the_same_values():
    budget, n = 64, 100
    rng = np.random.default_rng(0)
    full = _setup(n, planning_budget=10_000, discount=0.9)
    rolling = _setup(n, planning_budget=budget, discount=0.9)
    for _ in range(2000):
        s, c, e = int(rng.integers(n)), int(rng.integers(3)), int(rng.integers(n))
        r = float(rng.uniform(-1, 1))
        for model, planner in (full, rolling):
            model.record(s, c, r, e)
            planner.observe(r)
    (model, planner), (model_r, planner_r) = full, rolling
    assert model_r.size > 20 * budget
    steps_per_sweep = -(-model_r.size // budget)
    for step in range(200 * steps_per_sweep):  # 200 sweeps, one budget at a time
        planner_r.plan(model_r, n, step % n)
        assert planner_r.backups <= budget + len(model_r.entries_of(step % n))
    _converge(model, planner, n, sweeps=200)
    np.testing.assert_allclose(planner_r.value[:n], planner.value[:n], atol=1e-3)


def _chain_run(agent, length, steps):
    """A line of cells; FORWARD moves up, BACK down; the far end pays +1 and starts over."""
    cell, starts, first_moves, reward = 0, 0, [], 0.0
    for _ in range(steps):
        sensors = np.zeros(length)
        sensors[cell] = 1.0
        action = agent.step(sensors, reward)
        if cell == 0:
            first_moves.append(int(action.argmax()) if action.max() > 0 else NONE)
        if cell == length - 1:
            cell, reward, starts = 0, 0.0, starts + 1
            continue
        move = 1 if action[FORWARD] > 0.5 else -1 if action[BACK] > 0.5 else 0
        cell = min(max(cell + move, 0), length - 1)
        reward = 1.0 if cell == length - 1 else -0.01 * abs(move)
    return starts, first_moves


def test_the_agent_takes_the_first_step_right_once_it_has_seen_the_chain():
    agent = Agent(10, 2, seed=3)
    starts, first_moves = _chain_run(agent, 10, 3000)
    assert starts > 100  # it walks the chain over and over
    assert first_moves[-50:] == [FORWARD] * 50


def test_the_kept_pair_terms_equal_a_fresh_derivation_through_forgetting_and_restoring():
    """`Model.tries`, `mean_reward` and `departures` and the planner's `unknown` are kept as records
    come; they must equal what the counts give afresh, also after the table forgot entries and
    situations and after a checkpoint."""
    agent = Agent(4, 3, seed=3, max_entries=60, max_situations=16)
    rng = np.random.default_rng(0)
    for _ in range(600):
        agent.step((rng.random(4) < 0.5).astype(float), float(rng.uniform(-1.0, 1.0)))
    for copy in (agent, Agent.from_bytes(agent.to_bytes())):
        model, planner, n = copy.model, copy.planner, copy.situations.size
        assert copy.model.generation > 0  # the table was cleaned or renumbered
        planner.plan(model, n, 0)
        count = model.count[:n]
        np.testing.assert_array_equal(model.tries[:n], np.maximum(count, 1.0))
        np.testing.assert_array_equal(
            model.mean_reward[:n], model.reward_sum[:n] / np.maximum(count, 1.0)
        )
        np.testing.assert_array_equal(model.departures[:n], count.sum(axis=1))
        fresh = planner.unknown(count, count.sum(axis=1), model.branches())
        np.testing.assert_array_equal(planner._unknown[:n], fresh)
        assert model.touched == []

"""The discretiser bins a graded sensor that the situations blur, and leaves a camera's alone."""

from __future__ import annotations

import numpy as np

from agent_proc.discretiser import SPREAD_SAMPLES, Discretiser
from agent_proc.params import AgentParams


def _feed(d: Discretiser, states: np.ndarray, prototype_of) -> bool:
    changed = False
    for s in states:
        changed |= d.observe(s, prototype_of(s))
    return changed


def test_a_number_whose_situation_holds_all_its_values_is_binned():
    d = Discretiser(2, AgentParams(scalar_bins=4))
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(0.05, 0.95, SPREAD_SAMPLES), np.ones(SPREAD_SAMPLES)])
    first = states[0].copy()  # angle matching puts every reading in the first one's situation
    assert _feed(d, states, lambda s: first)
    assert d.order.tolist() == [0] and d.size == 2 + 4
    code = d.code(np.array([0.6, 1.0]))
    assert code.tolist() == [0.0, 1.0, 0.0, 0.0, 1.0, 0.0]  # the raw value moved to bin 2
    assert d.code(np.array([1.0, 0.0]))[2:].tolist() == [0.0, 0.0, 0.0, 1.0]  # 1 in the last bin


def test_views_that_stay_near_their_prototype_and_binary_sensors_stay_raw():
    d = Discretiser(3, AgentParams(scalar_bins=4))
    rng = np.random.default_rng(1)
    view = np.array([0.3, 0.7, 1.0])
    states = view + rng.normal(0.0, 0.01, (3 * SPREAD_SAMPLES, 3)) * [1, 1, 0]
    assert not _feed(d, states.clip(0, 1), lambda s: view)
    assert d.order.size == 0 and d.code(view) is view  # nothing binned: the sensors themselves
    assert d.graded.tolist() == [True, True, False]


def test_state_round_trip_and_off_switch():
    d = Discretiser(1, AgentParams(scalar_bins=8))
    states = np.linspace(0.1, 0.9, SPREAD_SAMPLES)[:, None]
    _feed(d, states, lambda s: states[0])
    again = Discretiser(1, AgentParams(scalar_bins=8))
    again.load_state(d.state())
    assert again.size == d.size and np.array_equal(again.code(states[5]), d.code(states[5]))
    off = Discretiser(1, AgentParams(scalar_bins=0))
    assert not _feed(off, states, lambda s: states[0]) and off.size == 1

"""Deliberation's bar: the present reward, or what not acting leads to where that is worse."""

import numpy as np

from agent_proc.deliberation import Deliberation
from agent_proc.model import Model
from agent_proc.params import AgentParams

N = 6
HEAD = 0
ACTIONS = slice(4, 6)
PUSH = 4
"""The first action channel, as a feature index."""


def _table(passive_value: float, push_value: float) -> tuple[Model, Deliberation, np.ndarray]:
    """A model where, in one context, not acting has paid `passive_value` and the first
    action `push_value` (trace length 1: each entry's value is the reward it met)."""
    params = AgentParams(reward_trace_length=1)
    model = Model(N, params)
    context = np.zeros(N)
    context[HEAD] = 1.0
    effect = np.zeros(N)
    effect[1] = 1.0
    for _ in range(5):
        model.train(context, HEAD, effect, passive_value, N)
        model.train(context, PUSH, effect, push_value, N)
    return model, Deliberation(ACTIONS, N, params), context


def test_bar_is_the_reward_where_not_acting_pays_better():
    model, deliberation, context = _table(passive_value=0.5, push_value=-0.2)
    prediction = model.predict(context, N, HEAD)
    assert (
        deliberation.bar(
            prediction.entries, model.similarity(prediction, prediction.entries), 0.0, model
        )
        == 0.0
    )
    assert deliberation.choose(prediction, N, 0.0, model) is None  # nothing beats the present


def test_bar_drops_to_not_acting_where_that_leads_somewhere_worse():
    # CartPole: 0 now, a fall ahead if the agent leaves it to chance; the push that fails less
    # is chosen although it promises less than the present 0.
    model, deliberation, context = _table(passive_value=-0.6, push_value=-0.2)
    prediction = model.predict(context, N, HEAD)
    np.testing.assert_allclose(
        deliberation.bar(
            prediction.entries, model.similarity(prediction, prediction.entries), 0.0, model
        ),
        -0.6,
    )
    assert deliberation.choose(prediction, N, 0.0, model) == PUSH - ACTIONS.start


def test_an_action_worse_than_not_acting_is_never_chosen():
    model, deliberation, context = _table(passive_value=-0.2, push_value=-0.6)
    prediction = model.predict(context, N, HEAD)
    assert deliberation.choose(prediction, N, 0.0, model) is None


def test_bar_is_the_reward_without_any_passive_entry():
    params = AgentParams(reward_trace_length=1)
    model = Model(N, params)
    context = np.zeros(N)
    context[HEAD] = 1.0
    model.train(context, PUSH, context, -0.3, N)
    prediction = model.predict(context, N, HEAD)
    similarity = model.similarity(prediction, prediction.entries)
    assert Deliberation(ACTIONS, N, params).bar(prediction.entries, similarity, 0.25, model) == 0.25

"""Oracles of the Gymnasium environments the bridge knows (used only to normalise scores).

Value iteration on the environment's own transition table (`env.unwrapped.P`: FrozenLake, Taxi,
CliffWalking) under the mapped reward; CartPole a hand-written balance rule; MountainCar
energy pumping (push the way it already moves).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..base import Arrays, Oracle
from .known import RewardScale, defaults_for
from .spaces import ActionMapping

__all__ = ["make_oracle", "value_iteration_policy"]

ORACLE_DISCOUNT = 0.99
"""Discount of the value-iteration oracle: plans for the long run and converges."""
ORACLE_ITERATIONS = 2000
"""Most sweeps of value iteration (the toy-text tables have at most a few hundred states)."""


def value_iteration_policy(
    table: dict[int, dict[int, list[tuple[float, int, float, bool]]]],
    scale: RewardScale,
    discount: float = ORACLE_DISCOUNT,
) -> np.ndarray:
    """The greedy policy of value iteration on a toy-text transition table under `scale`.

    Args:
        table: `env.unwrapped.P`: P[state][action] = [(prob, next_state, reward, terminated)].
        scale: The reward mapping the suite scores with.
        discount: Discount per step.

    Returns:
        The best action of every state (int64, one per state).
    """
    n_s = len(table)
    n_a = len(table[0])
    rows = [
        (s, a, p, s2, scale(r, t), t)
        for s in table
        for a in table[s]
        for p, s2, r, t in table[s][a]
    ]
    s_i, a_i, p, s2, r, t = (np.array(c) for c in zip(*rows, strict=True))
    cont = discount * (1.0 - t.astype(np.float64))
    v = np.zeros(n_s)
    q = np.zeros((n_s, n_a))
    for _ in range(ORACLE_ITERATIONS):
        q[:] = 0.0
        np.add.at(q, (s_i, a_i), p * (r + cont * v[s2]))
        new = q.max(axis=1)
        if np.max(np.abs(new - v)) < 1e-9:
            v = new
            break
        v = new
    return q.argmax(axis=1).astype(np.int64)


def _cartpole(obs: np.ndarray) -> int:
    """Push towards where the pole is falling, with a gentle pull back to the track's center."""
    x, x_dot, theta, theta_dot = obs
    return int(theta + 0.3 * theta_dot + 0.05 * x + 0.1 * x_dot > 0.0)


def _mountaincar(obs: np.ndarray) -> int:
    """Energy pumping: push the way the car already moves."""
    return 2 if obs[1] >= 0.0 else 0


def make_oracle(env_id: str, env: Any, amap: ActionMapping, scale: RewardScale) -> Oracle | None:
    """The known-good policy of the environment `env_id`, or None if there is none.

    Args:
        env_id: The Gymnasium id.
        env: The environment (a value-iteration oracle plans on its transition table).
        amap: The world's action mapping (the oracle answers in action channels).
        scale: The reward mapping the oracle plans under.
    """
    kind = defaults_for(env_id).oracle
    rule: Callable[[np.ndarray], int]
    if kind == "value_iteration":
        table = getattr(env.unwrapped, "P", None)
        if table is None:
            return None
        plan: list[np.ndarray] = []  # planned on first use: making the task stays cheap

        def rule(obs: np.ndarray) -> int:
            if not plan:
                plan.append(value_iteration_policy(table, scale))
            return int(plan[0][int(obs[0])])  # P's keys are the states' and actions' values

    elif kind == "cartpole":
        rule = _cartpole
    elif kind == "mountaincar":
        rule = _mountaincar
    else:
        return None

    def oracle(obs: Arrays) -> np.ndarray:
        return amap.channels_for(rule(obs["obs"]))

    return oracle

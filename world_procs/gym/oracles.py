"""Oracles of the Gymnasium environments the bridge knows (used only to normalise scores).

Each acts on the raw observation and answers in the world's action channels; the measured level
of each is in its function's docstring (`tests/world/test_gym_oracles.py` checks them):

- FrozenLake, Taxi, CliffWalking: value iteration on the environment's own transition table
  (`env.unwrapped.P`) under the mapped reward.
- Blackjack: the optimal strategy by dynamic programming over the game's rules (`blackjack_policy`).
- CartPole: a hand-written balance rule.
- MountainCar, MountainCarContinuous: energy pumping (push the way the car already moves).
- Acrobot: energy pumping (torque the way the elbow already turns).
- Pendulum: energy-based swing-up, then a PD balance near upright.

A Box action goes through the bridge's levels: the oracle asks for a value, and the level nearest
to it is the channel it turns on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..base import Arrays, Oracle
from .known import RewardScale, defaults_for
from .spaces import ActionMapping

__all__ = ["blackjack_policy", "make_oracle", "value_iteration_policy"]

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


def _mountaincar_continuous(obs: np.ndarray) -> np.ndarray:
    """Energy pumping at full force: push the way the car moves; from rest, left first.

    The start is at rest in the valley; backing up the left slope first gives the run-up that
    reaches the flag soonest (75-83 steps from starts across [-0.6, -0.4], against 105-111
    pushing right first). Measured through the bridge (30,000 steps, seed 0): 372 flags, an
    episode every 80 steps (its reset step included), +0.0114 mapped reward per step.
    """
    return np.array([1.0 if obs[1] > 0.0 else -1.0])


def _acrobot(obs: np.ndarray) -> int:
    """Energy pumping: torque the way the elbow turns.

    The motor's power into the two links is torque times the elbow's angular velocity
    (`obs[5]`), so full torque of that sign adds energy as fast as the motor can.
    Measured through the bridge (30,000 steps, seed 0): 341 goals, an episode every 88 steps
    (its reset step included), +0.0016 mapped reward per step.
    """
    return 2 if obs[5] > 0.0 else 0  # actions: torque -1, 0, +1


PENDULUM_GRAVITY_TERM = 15.0
"""3 g / (2 l) of Gymnasium's pendulum (g 10, l 1): its angular acceleration per sin(theta)."""
PENDULUM_MAX_TORQUE = 2.0
"""The torque limit of the action space."""
PENDULUM_BALANCE_COS = 0.9
"""Balance (PD) once cos(theta) is above this (within 26 degrees of upright); pump below."""
PENDULUM_KP, PENDULUM_KD = 10.0, 2.0
"""PD gains of the balance: torque = -KP theta - KD omega (theta 0 upright)."""


def _pendulum(obs: np.ndarray) -> np.ndarray:
    """Energy-based swing-up, then a PD balance near upright.

    Energy E = omega^2 / 2 + 15 (cos theta - 1) is 0 upright at rest and changes at 3 u omega:
    below 0, full torque the way the pendulum swings adds it fastest; at or above, coast. Near
    upright a PD rule holds it. Measured: -150 raw return a 200-step episode from random
    starts (100 episodes, seed 0), and through the bridge (30,000 steps, seed 0) -0.047 mapped
    reward per step, 25,221 steps upright (`known.EVENTS`).
    """
    cos_theta, sin_theta, omega = obs
    if cos_theta > PENDULUM_BALANCE_COS:
        theta = float(np.arctan2(sin_theta, cos_theta))
        return np.array([-PENDULUM_KP * theta - PENDULUM_KD * omega])
    energy = 0.5 * omega**2 + PENDULUM_GRAVITY_TERM * (cos_theta - 1.0)
    return np.array([PENDULUM_MAX_TORQUE * np.sign(omega) if energy < 0.0 else 0.0])


BLACKJACK_CARDS = np.array([1, 2, 3, 4, 5, 6, 7, 8, 9, 10])
"""Card values (the ace is 1): Gymnasium's infinite deck."""
BLACKJACK_CARD_P = np.array([1, 1, 1, 1, 1, 1, 1, 1, 1, 4]) / 13.0
"""The chance of each value: one rank each, four for ten (10, J, Q, K)."""
BLACKJACK_DEALER_STANDS = 17
"""The dealer draws until its hand is worth this or more (it stands on a soft 17)."""
BLACKJACK_SUMS = 32
"""Player sums the observation holds (0..31: a bust hand is shown before the reset)."""


def _hand_after(total: int, soft: bool, card: int) -> tuple[int, bool]:
    """A hand's worth and whether an ace counts 11 in it, after drawing `card` (past 21: bust)."""
    if soft and total + card > 21:
        return total + card - 10, False  # the ace falls back to 1
    if card == 1 and total + 11 <= 21:
        return total + 11, True
    return total + card, soft


def _dealer_finals(showing: int) -> np.ndarray:
    """The chance of each final worth of the dealer's hand (0: bust, else 17..21) for a card up.

    Dynamic programming over the dealer's hands (worth, soft): a hand under 17 draws (the hole
    card is drawn like any other), and its finals are its next hands' finals, weighed by the
    cards' chances.
    """
    known: dict[tuple[int, bool], np.ndarray] = {}

    def finals(total: int, soft: bool) -> np.ndarray:
        if total > 21 or total >= BLACKJACK_DEALER_STANDS:
            return np.eye(22)[0 if total > 21 else total]
        if (total, soft) not in known:
            known[total, soft] = sum(
                p * finals(*_hand_after(total, soft, int(card)))
                for card, p in zip(BLACKJACK_CARDS, BLACKJACK_CARD_P, strict=True)
            )
        return known[total, soft]

    return finals(*_hand_after(0, False, showing))


def blackjack_policy() -> np.ndarray:
    """The optimal Blackjack strategy, by dynamic programming over the rules (hit 1, stick 0).

    The player's sum, the dealer's card and whether the player's ace counts 11 are a Markov
    state (the deck is infinite), so the value of every state is the larger of sticking (the
    dealer then draws to 17: its finals' distribution, `_dealer_finals`) and hitting (the value
    of each next state, -1 for a bust), swept `BLACKJACK_SUMS` times: each card takes a hand
    further from its start and no hand holds that many, so the values are then exact. Ties
    stick. Gymnasium's variants (`sab`, `natural`) differ only on a two-card 21, where sticking
    is best under any rule. Its expected result over the first deal: -0.043 a hand under
    Blackjack-v1's registered rules (`sab=True`), -0.047 with `sab=False`. Measured through the
    bridge (30,000 steps, seed 0): -0.041 a hand, -0.016 mapped reward per step (a hand and its
    reset step take 2.5 steps).

    Returns:
        The action of every observation, indexed [player sum, dealer card, usable ace].
    """
    finals = np.array([_dealer_finals(d) for d in range(11)])  # row 0 unused (no card 0)
    worth = np.arange(22)
    stick = np.zeros((BLACKJACK_SUMS, 11, 2))
    for total in range(22):  # win against a lower worth (a dealer's bust is worth 0), draw on a tie
        stick[total, :, :] = (finals @ np.sign(total - worth))[:, None]
    nxt = np.zeros((BLACKJACK_SUMS, 2, len(BLACKJACK_CARDS), 2), dtype=np.int64)
    for total in range(22):
        for soft in (0, 1):
            for i, card in enumerate(BLACKJACK_CARDS):
                nxt[total, soft, i] = _hand_after(total, bool(soft), int(card))
    value = stick.copy()
    hit = np.full_like(stick, -1.0)
    for _ in range(BLACKJACK_SUMS):  # a hand has fewer cards than this: the values are final
        value[22:] = -1.0  # a bust
        after = value[nxt[..., 0], :, nxt[..., 1]]  # (sum, soft, card, dealer)
        hit = np.einsum("c,tscd->tds", BLACKJACK_CARD_P, after)
        value = np.maximum(stick, hit)
    return (hit > stick).astype(np.int64)


Rule = Callable[[np.ndarray], Any]
"""Raw observation -> the Gymnasium action (an int, or a Box action's values)."""

_RULES: dict[str, Rule] = {
    "cartpole": _cartpole,
    "mountaincar": _mountaincar,
    "mountaincar_continuous": _mountaincar_continuous,
    "acrobot": _acrobot,
    "pendulum": _pendulum,
}
"""The oracles that need no plan, by `EnvDefaults.oracle` kind."""


def _planned(plan: Callable[[], np.ndarray], index: Callable[[np.ndarray], Any]) -> Rule:
    """A rule that looks the observation up in a table planned on first use (a task stays cheap)."""
    table: list[np.ndarray] = []

    def rule(obs: np.ndarray) -> int:
        if not table:
            table.append(plan())
        return int(table[0][index(obs)])

    return rule


def make_oracle(env_id: str, env: Any, amap: ActionMapping, scale: RewardScale) -> Oracle | None:
    """The known-good policy of the environment `env_id`, or None if there is none.

    Args:
        env_id: The Gymnasium id.
        env: The environment (a value-iteration oracle plans on its transition table).
        amap: The world's action mapping (the oracle answers in action channels).
        scale: The reward mapping the oracle plans under.
    """
    kind = defaults_for(env_id).oracle
    rule: Rule
    if kind == "value_iteration":
        table = getattr(env.unwrapped, "P", None)
        if table is None:
            return None
        # P's keys are the states' and actions' values
        rule = _planned(lambda: value_iteration_policy(table, scale), lambda obs: int(obs[0]))
    elif kind == "blackjack":
        rule = _planned(blackjack_policy, lambda obs: tuple(int(v) for v in obs))
    elif kind in _RULES:
        rule = _RULES[kind]
    else:
        return None

    def oracle(obs: Arrays) -> np.ndarray:
        return amap.channels_for(rule(obs["obs"]))

    return oracle

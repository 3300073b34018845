"""The textbook baseline: tabular Q-learning with the sensor vector as the state.

What a user reaches for first to check an agent (Sutton & Barto, section 6.5): one row of action
values per distinct sensor vector, the one-step update

    Q(s, a) <- Q(s, a) + alpha * (r + gamma * max_b Q(s', b) - Q(s, a))

applied when the next step's sensors and reward arrive, and an epsilon-greedy choice of one
action channel at full strength (ties broken at random). New rows start at 0. The defaults are
the issue's: alpha 0.1, gamma 0.99, epsilon 0.1. The stream is continuing, as BECCA's worlds
are: an episode's reset is one more step (the Gymnasium bridge's first observation has reward 0),
so the update bootstraps across it, exactly as BECCA's planner sees it.

It reads the same sensors through the same preprocessing as any agent, so over the bus it runs
as the agent process (`becca run TASK --agent qlearn`); the suite scores it beside BECCA.
"""

from __future__ import annotations

import numpy as np

from .mathops import grow

__all__ = ["QLearner"]

ALPHA = 0.1
"""Step size of the update."""
GAMMA = 0.99
"""Discount of the next state's value."""
EPSILON = 0.1
"""Chance per step of a uniformly random action."""


class QLearner:
    """Tabular epsilon-greedy Q-learning over exact sensor vectors."""

    def __init__(
        self,
        n_sensors: int,
        n_actions: int,
        seed: int | None = None,
        alpha: float = ALPHA,
        gamma: float = GAMMA,
        epsilon: float = EPSILON,
        **_: object,
    ) -> None:
        """Builds an empty table.

        Args:
            n_sensors: Sensor channels (the state is their exact values).
            n_actions: Action channels; each action sets one of them to 1.
            seed: Seed of the exploration generator.
            alpha: Step size in (0, 1].
            gamma: Discount in [0, 1).
            epsilon: Exploration probability in [0, 1].

        Raises:
            ValueError: For no action channel or a parameter out of range.
        """
        if n_actions < 1:
            raise ValueError(
                f"QLearner needs at least one action channel, got n_actions={n_actions}"
            )
        for name, value, in_range in (
            ("alpha", alpha, 0.0 < alpha <= 1.0),
            ("gamma", gamma, 0.0 <= gamma < 1.0),
            ("epsilon", epsilon, 0.0 <= epsilon <= 1.0),
        ):
            if not in_range:
                raise ValueError(f"QLearner: {name}={value} is out of range")
        self.n_sensors = n_sensors
        self.n_actions = n_actions
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self._rng = np.random.default_rng(seed)
        self._rows: dict[bytes, int] = {}
        self.q = np.zeros((64, n_actions))
        """One row of action values per distinct sensor vector seen."""
        self._previous: tuple[int, int] | None = None
        """(row, action) of the step before, waiting for its reward and next state."""

    def _row(self, sensors: np.ndarray) -> int:
        key = np.asarray(sensors, dtype=np.float64).tobytes()
        row = self._rows.get(key)
        if row is None:
            row = len(self._rows)
            self.q = grow(self.q, row + 1)
            self._rows[key] = row
        return row

    def step(self, sensors: np.ndarray, reward: float) -> np.ndarray:
        """Updates the previous step's value with `reward`, then returns one action channel on."""
        row = self._row(sensors)
        values = self.q[row]
        if self._previous is not None:
            before, action = self._previous
            target = reward + self.gamma * float(values.max())
            self.q[before, action] += self.alpha * (target - self.q[before, action])
        if self._rng.random() < self.epsilon:
            action = int(self._rng.integers(self.n_actions))
        else:
            best = np.flatnonzero(values == values.max())
            action = int(best[0] if best.size == 1 else best[self._rng.integers(best.size)])
        self._previous = (row, action)
        out = np.zeros(self.n_actions)
        out[action] = 1.0
        return out

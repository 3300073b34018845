"""The chance baseline: one uniformly random action channel fully on each step."""

from __future__ import annotations

import numpy as np

__all__ = ["RandomAgent"]


class RandomAgent:
    """Ignores what it senses; its score is what a task gives by chance."""

    def __init__(
        self, n_sensors: int, n_actions: int, seed: int | None = None, **_: object
    ) -> None:
        if n_actions < 1:
            raise ValueError(
                f"RandomAgent needs at least one action channel, got n_actions={n_actions}"
            )
        self.n_sensors = n_sensors
        self.n_actions = n_actions
        self._rng = np.random.default_rng(seed)
        self._action = np.zeros(n_actions)

    def step(self, sensors: np.ndarray, reward: float) -> np.ndarray:
        """Returns a one-hot action on a random channel."""
        self._action[:] = 0.0
        self._action[self._rng.integers(self.n_actions)] = 1.0
        return self._action.copy()

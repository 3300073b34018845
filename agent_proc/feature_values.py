"""Feature values: what each cause is worth, predicted from the sensed features it shares.

PROTOTYPE. Q(phi, c) = phi . W[:, c] over the sensed code phi (a constant first), learned by
Sarsa(lambda) with replacing traces and normalised steps.
"""

from __future__ import annotations

import numpy as np

from .mathops import widen
from .params import AgentParams

__all__ = ["FeatureValues"]



class FeatureValues:
    """A linear value of every cause over the sensed code, and how often each feature was tried."""

    def __init__(self, n_sensed: int, n_causes: int, params: AgentParams) -> None:
        self.n_causes = n_causes
        self.size = n_sensed + 1
        self.rate = params.value_rate
        self.decay = params.discount * params.value_trace
        self.discount = params.discount
        self.known_count = params.known_count
        self.weights = np.zeros((self.size, n_causes))
        self.trace = np.zeros((self.size, n_causes))
        self.tried = np.zeros((self.size, n_causes))
        """Per feature and cause: the feature's activity summed over the steps the cause was taken."""
        self._phi = np.zeros(self.size)
        self._prev = np.zeros(self.size)
        self._prev_cause = -1

    def widen(self, n_sensed: int) -> None:
        """The sensed code grew to `n_sensed` entries (new features start unknown, at 0)."""
        size = n_sensed + 1
        for name in ("weights", "trace", "tried", "_phi", "_prev"):
            setattr(self, name, widen(getattr(self, name), size))
        self.size = size

    def predict(self, sensed: np.ndarray) -> np.ndarray:
        """Q of every cause for the sensed code (kept for `known` and `learn`)."""
        phi = self._phi
        phi[0] = 1.0
        phi[1 : 1 + sensed.size] = sensed
        phi[1 + sensed.size :] = 0.0
        return phi @ self.weights

    def learn(self, reward: float, q: np.ndarray, cause: int) -> None:
        """The Sarsa(lambda) step for the transition that ended now, then traces the new pair.

        Args:
            reward: The reward that came with the present state.
            q: `predict`'s values for the present state.
            cause: The cause taken now (outside 0..n_causes-1: none learnable).
        """
        learnable = 0 <= cause < self.n_causes
        if self._prev_cause >= 0:
            target = reward + (self.discount * q[cause] if learnable else 0.0)
            delta = target - float(self._prev @ self.weights[:, self._prev_cause])
            self.weights += (self.rate * delta) * self.trace
        self.trace *= self.decay
        if not learnable:
            self._prev_cause = -1
            return
        phi = self._phi
        active = phi > 0.0
        self.trace[active] = 0.0
        self.trace[active, cause] = phi[active] / float(phi @ phi)
        self.tried[:, cause] += phi
        self._prev[:] = phi
        self._prev_cause = cause

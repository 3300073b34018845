"""Reactive action selection: the value of each cause, read straight off the sensed features.

The paper: "the entire feature activity vector is used to seed predictions from the model and
actions are executed with a magnitude proportional to the quality of match". Here the sensed
features (the sensors, with graded ones binned by the discretiser) each carry a value per cause,
and the value of a cause in the present is the sum over the active features,

    Q(phi, c) = w_0c + sum_f phi_f w_fc,

learned by Watkins's Q(lambda): off-policy, so it learns the greedy values from every step
whoever acts, with replacing traces cut where the step left the greedy path, and steps
normalised by |phi|^2. (Sarsa(lambda) learned less inside the arbiter's contest: Acrobot seed 0
-0.0067 against -0.0027.) A state never met
before is valued by what its features earned elsewhere: this is where experience carries over
between similar states, which the situations (`situations.py`), one table row per sensed state,
cannot do. Acrobot is the case in point: its tip rises when the torque follows one joint's turn,
a rule over one velocity feature, while its 6 readings make a new situation on most steps.

Reaction chooses the cause of highest value (ties at random), at full strength; whether it or
deliberation acts is the arbiter's call (`arbiter.py`).
"""

from __future__ import annotations

import numpy as np

from .mathops import widen
from .params import AgentParams

__all__ = ["Reaction"]


class Reaction:
    """A linear value of every cause over the sensed features, and its choice."""

    def __init__(self, n_sensed: int, n_causes: int, params: AgentParams) -> None:
        """Starts with every value at 0, for a sensed code of `n_sensed` entries."""
        self.n_causes = n_causes
        self.rate = params.reaction_rate
        self.decay = params.discount * params.reaction_trace
        """Per step, the fading of the eligibility of past features (gamma * lambda)."""
        self.discount = params.discount
        size = n_sensed + 1
        self.weights = np.zeros((size, n_causes))
        """Row 0: the constant feature; row 1 + i: sensed feature i."""
        self.trace = np.zeros((size, n_causes))
        self._phi = np.zeros(size)
        self._phi[0] = 1.0
        self._prev = np.zeros(size)
        self._prev_cause = -1

    def widen(self, n_sensed: int) -> None:
        """The sensed code grew to `n_sensed` entries; the new features start at 0."""
        size = n_sensed + 1
        for name in ("weights", "trace", "_phi", "_prev"):
            setattr(self, name, widen(getattr(self, name), size))

    def predict(self, sensed: np.ndarray) -> np.ndarray:
        """The value of every cause for the sensed code (kept for `learn`)."""
        phi = self._phi
        phi[1 : 1 + sensed.size] = sensed
        phi[1 + sensed.size :] = 0.0
        return phi @ self.weights

    def choose(self, q: np.ndarray, rng: np.random.Generator) -> int:
        """The cause of highest value in `q`, ties drawn at random."""
        best = np.flatnonzero(q >= q.max())
        return int(best[rng.integers(best.size)]) if best.size > 1 else int(best[0])

    def learn(self, reward: float, q: np.ndarray, cause: int) -> None:
        """The Q(lambda) step of the transition that ended now; then traces the new pair.

        Args:
            reward: The reward that came with the present state.
            q: `predict`'s values for the present state.
            cause: The cause taken now (outside 0..n_causes-1: none to learn from).
        """
        learnable = 0 <= cause < self.n_causes
        if self._prev_cause >= 0:
            target = reward + self.discount * float(q.max())
            delta = target - float(self._prev @ self.weights[:, self._prev_cause])
            self.weights += (self.rate * delta) * self.trace
        if not learnable or q[cause] < q.max():  # off the greedy path: earlier credit stops here
            self.trace[:] = 0.0
        else:
            self.trace *= self.decay
        if not learnable:
            self._prev_cause = -1
            return
        phi = self._phi
        active = phi > 0.0
        self.trace[active] = 0.0
        self.trace[active, cause] = phi[active] / float(phi @ phi)
        self._prev[:] = phi
        self._prev_cause = cause

    def state(self) -> dict[str, object]:
        """Arrays that restore this learner exactly."""
        return {
            "weights": self.weights,
            "trace": self.trace,
            "prev": self._prev,
            "prev_cause": self._prev_cause,
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.weights = np.array(state["weights"], dtype=np.float64)
        self.trace = np.array(state["trace"], dtype=np.float64)
        self._prev = np.array(state["prev"], dtype=np.float64)
        self._prev_cause = int(state["prev_cause"])  # type: ignore[call-overload]
        self._phi = np.zeros(self.weights.shape[0])
        self._phi[0] = 1.0

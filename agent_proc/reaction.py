"""Reactive action selection: soft actions from every situation the present resembles.

The paper: "the entire feature activity vector is used to seed predictions from the model and
actions are executed with a magnitude proportional to the quality of match with each
transition". The sensed state is matched by angle similarity against every known situation;
each situation it resembles votes for its best action (by the planner's values) with weight
similarity x log(count + 1), so well-known, well-matched situations weigh most; an action's
magnitude is its share of the votes (1 only when every resembling situation agrees). Votes for
"no action" push nothing. It is summed with the deliberate action by the bounded sum.

Off by default (`AgentParams.reaction`), as in the January 2012 release: its soft actions add
to the lattice worlds' steps and move the agent off a rewarded cell. `becca bench agent`
measures what it contributes.
"""

from __future__ import annotations

import numpy as np

from .mathops import angle_similarity

__all__ = ["Reaction"]


class Reaction:
    """Soft, immediate actions from the situations that resemble the present."""

    def __init__(self, n_actions: int) -> None:
        """For `n_actions` action channels (cause `n_actions` is no action)."""
        self.n_actions = n_actions

    def react(
        self,
        state: np.ndarray,
        prototypes: np.ndarray,
        norms: np.ndarray,
        q: np.ndarray,
        visits: np.ndarray,
    ) -> np.ndarray:
        """Reactive magnitudes in [0, 1] for the sensed `state`.

        Args:
            state: The sensed state.
            prototypes: The known situations' states (one row each).
            norms: Their norms.
            q: The planner's values of every situation's causes.
            visits: Steps spent in each situation.
        """
        out = np.zeros(self.n_actions)
        if prototypes.shape[0] == 0:
            return out
        norm = float(np.sqrt(state @ state))
        similarity = angle_similarity(prototypes @ state, norms * norm)
        weight = np.maximum(similarity, 0.0) * np.log1p(visits)
        best = q.argmax(axis=1)
        acts = best < self.n_actions
        total = float(weight.sum())
        if total > 0.0 and acts.any():
            out += np.bincount(best[acts], weights=weight[acts], minlength=self.n_actions) / total
        return np.minimum(out, 1.0, out=out)

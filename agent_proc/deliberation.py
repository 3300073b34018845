"""Deliberative action selection: one transition, chosen for its value, executed at full strength.

The paper: "actions from a single transition, chosen both for its similarity to the current
state and for its expected reward, are executed with a magnitude of one". The planner
(`planner.py`) has valued every cause of the current situation over the whole model, so the
choice is the cause of highest value; ties (every cause untried, say) are broken at random by
the agent's generator. A chosen action is executed at magnitude 1; choosing "no action" leaves
the world to itself for a step.

The chosen transition also sets the goals: the sensed features its effects are expected to
bring (the model's frequencies times each effect situation's features). Goals raise those
features' salience, so attention follows the plan: the paper's goal-directed attention. Goals
no longer decide the action (in the 2012 code they chained one-step choices into plans, which
the planner now does over the whole model).
"""

from __future__ import annotations

import numpy as np

from .model import Model

__all__ = ["Deliberation"]

TIE = 1e-9
"""Values this close to the best count as tied."""


class Deliberation:
    """The choice of one cause per step, and the goals it sets for attention."""

    def __init__(self, n_actions: int, n_sensed: int, capacity: int) -> None:
        """Prepares goals over `capacity` features, of which the first `n_sensed` are sensed."""
        self.n_actions = n_actions
        self.n_sensed = n_sensed
        self.goals = np.zeros(capacity)
        self.chosen = -1
        """Cause chosen at the last deliberation (`n_actions`: no action; -1: none yet)."""

    def choose(self, q: np.ndarray, rng: np.random.Generator) -> int:
        """The cause of highest value in `q` (one per action channel, then no action)."""
        best = np.flatnonzero(q >= q.max() - TIE)
        cause = int(best[0] if best.size == 1 else best[rng.integers(best.size)])
        self.chosen = cause
        return cause

    def set_goals(self, model: Model, context: int, cause: int, prototypes: np.ndarray) -> None:
        """Goals: the sensed features `cause` in `context` is expected to lead to."""
        goals = self.goals[: self.n_sensed]
        goals[:] = 0.0
        causes, effects, probability = model.predict(context)
        mine = causes == cause
        if mine.any():
            goals += probability[mine] @ prototypes[effects[mine]]

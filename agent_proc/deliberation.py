"""Deliberative action selection: one transition, chosen for its value, executed at full strength.

The paper: "actions from a single transition, chosen both for its similarity to the current
state and for its expected reward, are executed with a magnitude of one". The planner
(`planner.py`) has valued every cause of the current situation over the whole model, so the
choice is the cause of highest value. A chosen action is executed at magnitude 1; choosing "no
action" leaves the world to itself for a step.

Ties persist. Causes within `tie_tolerance` of the best count as equally good; among them the
agent keeps its last choice if it has been tried here, and draws another at random with chance
1 / `tie_persistence` per step (or when its last choice is no longer among the best). Why: where
the model sees no difference, a fresh coin each step makes the agent dither, and dithering
explores nothing; a choice kept for a while carries the agent somewhere its model has not been.
CartPole over seeds 0-4, in-process at 30,000 steps: -0.0032 against -0.0053 with a fresh draw
each step (the pole drifts one way for a while, the model learns where that leads, and the
values part before it falls). Over seeds 0-7 a tolerance of 1e-2 did worse (-0.0044 against
-0.0039), as did 1e-4 (-0.0042) and a persistence of 50 steps (-0.0040). Causes not yet tried
tie at the planner's optimism; those ties are broken afresh, since keeping the last action there
as well led image1d on seed 2 into a two-step loop (0.44 instead of 0.85).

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


class Deliberation:
    """The choice of one cause per step, and the goals it sets for attention."""

    def __init__(
        self,
        n_actions: int,
        n_sensed: int,
        capacity: int,
        tie_tolerance: float = 1e-3,
        tie_persistence: float = 20.0,
    ) -> None:
        """Prepares goals over `capacity` features, of which the first `n_sensed` are sensed."""
        self.n_actions = n_actions
        self.n_sensed = n_sensed
        self.tolerance = tie_tolerance
        self.switch = 1.0 / tie_persistence
        """Chance per step of drawing afresh among equally good causes."""
        self.goals = np.zeros(capacity)
        self.chosen = -1
        """Cause chosen at the last deliberation (`n_actions`: no action; -1: none yet)."""

    def choose(
        self, q: np.ndarray, rng: np.random.Generator, tried: np.ndarray | None = None
    ) -> int:
        """The cause of highest value in `q` (one per action channel, then no action).

        Args:
            q: Planned value of each cause in the current situation.
            rng: The agent's generator (ties).
            tried: Per cause, whether it has been tried here (None: all have); only a tried
                last choice persists.
        """
        floor = q[q.argmax()] - self.tolerance  # a quarter of q.max()'s cost on a short row
        best = (q >= floor).nonzero()[0]
        last = self.chosen
        keep = last >= 0 and q[last] >= floor and (tried is None or bool(tried[last]))
        if best.size == 1:
            cause = int(best[0])
        elif keep and rng.random() >= self.switch:
            cause = last
        else:
            cause = int(best[rng.integers(best.size)])
        self.chosen = cause
        return cause

    def set_goals(self, model: Model, context: int, cause: int, prototypes: np.ndarray) -> None:
        """Goals: the sensed features `cause` in `context` is expected to lead to."""
        goals = self.goals[: self.n_sensed]
        effects, probability = model.predict(context, cause)
        if effects.size == 1:  # one sure effect (most pairs of a deterministic world): itself
            goals[:] = prototypes[effects[0]]
        elif effects.size:
            np.matmul(probability, prototypes[effects], out=goals)
        else:
            goals[:] = 0.0

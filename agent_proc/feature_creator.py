"""The feature creator: grouping plus feature creation and mapping, with the hierarchy loop.

Input layout (fixed for the agent's life): `[sensors, actions, created features]`. The action
part is the previous action; the created part is the previous step's feature activity, which
is what lets groups of features become features of the next level. The feature activity the
reinforcement learner sees uses the same layout with the *current* created features, so input
index i and feature index i always name the same thing.

Sensors pass through as level-0 features. The preprocessing's engineered basic features (the
paper's "basic features", `Preprocess.basic`) reach the agent as more sensors: the agent's input
is the sensors followed by the basic features (`world_procs.base.agent_inputs`), so they pass
through the same way and are grouped like any sensor.
"""

from __future__ import annotations

import numpy as np

from .feature_map import FeatureMap
from .grouping import Grouper
from .params import AgentParams

__all__ = ["FeatureCreator"]


class FeatureCreator:
    """Turns the input vector into the feature activity vector, creating features as it goes."""

    def __init__(self, n_base: int, params: AgentParams) -> None:
        """Sets up `n_base` level-0 inputs (sensors then actions) and the feature budget."""
        self.n_base = n_base
        self.capacity = n_base + params.max_features
        self.grouper = Grouper(n_base, self.capacity, params)
        self.feature_map = FeatureMap(self.capacity, params)

    @property
    def n_inputs(self) -> int:
        """Inputs (and features) in use: the base inputs plus every created feature."""
        return self.grouper.n_inputs

    def step(self, x: np.ndarray, features: np.ndarray) -> int:
        """Learns from input `x` and writes the feature activity into `features`.

        Args:
            x: Inputs, `capacity` long; entries past `n_inputs` are zero.
            features: Destination, `capacity` long.

        Returns:
            The number of features created this step.
        """
        fmap = self.feature_map
        if fmap.budget_left > 0:  # with the budget spent, co-activity has no further use
            group = self.grouper.update(x, allow_new_group=True)
            if group is not None:
                fmap.add_group(group)
        created = fmap.step(x, self.n_inputs, features[self.n_base :])
        for _, g in created:
            self.grouper.add_input(self.grouper.groups[g], self._siblings(g))
        features[: self.n_base] = x[: self.n_base]
        return len(created)

    def _siblings(self, g: int) -> np.ndarray:
        """Input indices of group g's features (they are mutually exclusive by winner-take-all)."""
        fmap = self.feature_map
        ids = fmap.slots[g, : fmap.group_size[g]]
        return self.n_base + ids[:-1]

    def stats(self) -> dict[str, list[int]]:
        """Groups and features per level (level 1 = groups of sensors and actions)."""
        fmap = self.feature_map
        levels = self.grouper.level[self.n_base : self.n_base + fmap.n_features]
        group_levels = np.array(
            [1 + int(self.grouper.level[m].max()) for m in self.grouper.groups], dtype=np.int64
        )
        top = int(max(levels.max(initial=0), group_levels.max(initial=0)))
        return {
            "groups_per_level": [int((group_levels == k).sum()) for k in range(1, top + 1)],
            "features_per_level": [int((levels == k).sum()) for k in range(1, top + 1)],
        }

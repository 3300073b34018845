"""Feature creation and mapping inside groups (the paper's "feature set" and "feature activity").

A feature is a unit vector in its group's input subspace. Each step, the group input is
compared with the nearest feature by angle; past a margin (and when the input is large enough)
the normalised input becomes a new feature, which tiles only the part of the subspace that
observations visit. Mapping projects each group input on its features and keeps only the
strongest vote per group (winner-take-all).

All groups are handled at once: features are rows of one matrix over the whole input space
(zero outside their group), and a padded slot table (groups x features per group) lets one
argmax do every group's winner-take-all.
"""

from __future__ import annotations

import math

import numpy as np

from .mathops import HALF_PI, TINY, grow
from .params import AgentParams

__all__ = ["FeatureMap"]

NO_FEATURE = -1
"""Slot value for an empty slot; it indexes the sentinel at the end of the vote buffer."""
MAX_REMEMBERED = 256
"""Input vectors whose activity is remembered; past it the memory starts afresh. Over 30,000
grid1d steps, 256 maps 3,282 inputs afresh and holds 1.71 MiB of agent arrays in all; 1,024
maps 2,712 and holds 2.66 MiB; 128 maps 3,808."""


class FeatureMap:
    """The features of every group, their creation, and the winner-take-all mapping."""

    def __init__(self, n_input_capacity: int, params: AgentParams) -> None:
        """Starts with no groups and room for `params.max_features` features."""
        self.params = params
        self.n_groups = 0
        self.n_features = 0
        budget = params.max_features
        self.weights = np.zeros((budget, n_input_capacity))
        """Feature unit vectors, one row per feature, zero outside the feature's group."""
        self.weights_sq = np.zeros((budget, n_input_capacity))
        """Squared weights: the vote is sqrt(sum_k f_k^2 x_k), 1 when every input is fully on."""
        self.feature_group = np.zeros(budget, dtype=np.int64)
        self.membership = np.zeros((0, n_input_capacity))
        """Group x input indicator, so all group-input norms come from one product."""
        self.slots = np.full((0, 1), NO_FEATURE, dtype=np.int64)
        """slots[g, k]: the k-th feature of group g, or NO_FEATURE."""
        self.group_size = np.zeros(0, dtype=np.int64)
        """Number of features in each group."""
        self._featureless = 0
        """Groups with no feature yet (their winner-take-all slot is empty)."""
        self._buffer = np.full(budget + 1, -np.inf)
        """Per-feature scratch values; its last element stays -inf for empty slots."""
        self._group_index = np.zeros(0, dtype=np.int64)
        """0..n_groups-1, for picking each group's winning slot."""
        self._remembered: dict[bytes, np.ndarray] = {}
        """Activity of each input vector met since the last feature or group was made."""
        self._norm_floor = max(params.min_input_size, TINY)
        """Smallest group-input norm divided by (smaller inputs never make features)."""
        self._cos_margin = math.cos(params.new_feature_margin * HALF_PI)
        """The cosine at the margin's angle: a group input's nearest feature below it is far."""

    @property
    def budget_left(self) -> int:
        """Features that may still be created."""
        return self.params.max_features - self.n_features

    def add_group(self, members: np.ndarray) -> None:
        """Registers a new group of inputs (it has no features until an input visits it)."""
        g = self.n_groups
        self.membership = grow(self.membership, g + 1)
        self.slots = grow(self.slots + 1, g + 1) - 1  # new rows are NO_FEATURE
        self.group_size = grow(self.group_size, g + 1)
        self._group_index = np.arange(self.slots.shape[0])
        self.membership[g, members] = 1.0
        self.n_groups = g + 1
        self._featureless += 1
        self._remembered.clear()

    def step(self, x: np.ndarray, n_inputs: int, out: np.ndarray) -> list[tuple[int, int]]:
        """Creates features where needed, then writes every feature's activity into `out`.

        A group whose input is farther than the margin from all its features (and not too
        small) gains the normalised input as a new feature. Then each group's input is
        projected on its features; the largest projection (the nearest feature by angle) wins,
        and its vote sqrt(sum_k f_k^2 x_k), which is 1 when all its inputs are fully on, is its
        activity. Every other feature of the group is 0.

        None of it changes while no feature or group is made, so an input vector met before
        gets the activity it had then, remembered: grid1d meets the same inputs on 94 % of its
        first 10,000 steps, image1d too, CartPole on 75 % (grid1d_cont on none).

        Args:
            x: The current inputs.
            n_inputs: How many entries of `x` are in use.
            out: Destination for the `n_features` activities (after creation).

        Returns:
            (feature id, group) for each feature created, in creation order.
        """
        G = self.n_groups
        if G == 0:
            return []
        xs = x[:n_inputs]
        key = xs.tobytes()
        activity = self._remembered.get(key)
        if activity is not None:
            out[: activity.size] = activity
            return []
        created = self._map(xs, out)
        if len(self._remembered) >= MAX_REMEMBERED:
            self._remembered.clear()
        self._remembered[key] = out[: self.n_features].copy()
        return created

    def _map(self, xs: np.ndarray, out: np.ndarray) -> list[tuple[int, int]]:
        """`step` on inputs `xs` met for the first time since the features last changed."""
        G = self.n_groups
        p = self.params
        n_inputs = xs.size
        projection = self._buffer
        F = self.n_features
        np.matmul(self.weights[:F, :n_inputs], xs, out=projection[:F])
        slots = self.slots[:G]
        votes = projection[slots]
        created = []
        if F < p.max_features:
            norms = np.sqrt(self.membership[:G, :n_inputs] @ (xs * xs))
            # A group is farther than the margin from its nearest feature (-inf: none yet) when
            # their cosine is below cos(margin): one comparison in place of an arccos per group.
            # Groups at or below the minimum input size never make a feature, so their norm is
            # floored to avoid dividing by 0.
            nearest = np.maximum.reduce(votes, axis=1)
            nearest /= np.maximum(norms, self._norm_floor)
            far = nearest < self._cos_margin
            candidates = (far & (norms > p.min_input_size)).nonzero()[0]
            if candidates.size:
                for g in candidates[: self.budget_left].tolist():
                    created.append((self._add_feature(g, xs, float(norms[g])), g))
                F = self.n_features
                slots = self.slots[:G]
                np.matmul(self.weights[:F, :n_inputs], xs, out=projection[:F])
                votes = projection[slots]
        out[:F] = 0.0
        if F == 0:
            return created
        winners = slots[self._group_index[:G], votes.argmax(axis=1)]
        if self._featureless:
            winners = winners[winners != NO_FEATURE]
        out[winners] = np.sqrt(self.weights_sq[winners, :n_inputs] @ xs)
        return created

    def _add_feature(self, g: int, xs: np.ndarray, norm: float) -> int:
        """Stores the normalised group input as feature number `n_features` of group `g`."""
        f = self.n_features
        vector = xs * self.membership[g, : xs.size] / norm
        self.weights[f, : xs.size] = vector
        self.weights_sq[f, : xs.size] = vector * vector
        self.feature_group[f] = g
        k = int(self.group_size[g])
        if k == 0:
            self._featureless -= 1
        self.slots = grow(self.slots + 1, k + 1, axis=1) - 1
        self.slots[g, k] = f
        self.group_size[g] = k + 1
        self.n_features = f + 1
        self._remembered.clear()
        return f

    def state(self) -> dict[str, object]:
        """Arrays and counters that restore this map exactly."""
        return {
            "n_groups": self.n_groups,
            "n_features": self.n_features,
            "weights": self.weights,
            "feature_group": self.feature_group,
            "membership": self.membership,
            "slots": self.slots,
            "group_size": self.group_size,
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.n_groups = int(state["n_groups"])  # type: ignore[arg-type]
        self.n_features = int(state["n_features"])  # type: ignore[arg-type]
        self.weights = np.array(state["weights"])
        self.weights_sq = self.weights * self.weights
        for name in ("feature_group", "membership", "slots", "group_size"):
            setattr(self, name, np.array(state[name]))
        self._group_index = np.arange(self.slots.shape[0])
        self._remembered = {}
        self._featureless = self.n_groups - int(np.count_nonzero(self.group_size[: self.n_groups]))

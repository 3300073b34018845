"""Grouping: inputs that are often co-active form groups (the paper's "separation into groups").

The co-activity estimate is asymmetric, as the paper asks: row i only moves while input i is
active, so C[i, j] estimates how active j is when i is active. If A is on whenever B is on,
C[B, A] is high, but C[A, B] is only as high as B is frequent when A is on. Co-inactivity never
counts.

Because row i is untouched while input i is zero, only active rows are updated each step, and
the steady growth of plasticity is applied lazily (in closed form) when a row next becomes
active. This gives exactly the per-step update at a cost proportional to the active inputs.
"""

from __future__ import annotations

import numpy as np

from .params import AgentParams

__all__ = ["Grouper"]


class Grouper:
    """Incremental asymmetric co-activity between inputs, and the groups it forms.

    Inputs are the agent's sensors, actions and created features, indexed `0..n_inputs-1`;
    created features are added with `add_input` as the feature map makes them.
    """

    def __init__(self, n_inputs: int, capacity: int, params: AgentParams) -> None:
        """Starts with `n_inputs` level-0 inputs and room for `capacity` inputs in all."""
        self.params = params
        self.n_inputs = n_inputs
        self.step_count = 0
        self.coactivity = np.zeros((capacity, capacity))
        self.plasticity = np.zeros((capacity, capacity))
        self.last_update = np.zeros(capacity, dtype=np.int64)
        """Step at which each row's plasticity was last brought up to date."""
        self.memberships = np.zeros(capacity)
        """Number of groups each input already belongs to (each discounts its activity)."""
        self.discount = np.ones(capacity)
        """exp(-group_discount * memberships): the factor on each input's activity."""
        self.blocked = np.zeros((capacity, capacity), dtype=bool)
        """Pairs that may not seed or join a group together: self, same group, or ancestry."""
        self.ancestors = np.zeros((capacity, capacity), dtype=bool)
        """ancestors[i, j]: input j contributes, through some group, to input i."""
        self.level = np.zeros(capacity, dtype=np.int64)
        """0 for sensors and actions; a feature is one level above its group's highest input."""
        self.blocked[np.arange(capacity), np.arange(capacity)] = True
        self.groups: list[np.ndarray] = []

    def update(self, x: np.ndarray, allow_new_group: bool) -> np.ndarray | None:
        """Updates co-activity with one input vector and forms at most one new group.

        Args:
            x: The current inputs (at least `n_inputs` values in [0, 1]).
            allow_new_group: False once the feature budget is spent.

        Returns:
            The member indices of a newly formed group, or None.
        """
        p = self.params
        n = self.n_inputs
        self.step_count += 1
        xs = x[:n]
        active = xs.nonzero()[0]
        if active.size == 0:
            return None
        weights = self.discount[:n] * xs
        # Rows of the active inputs only (gathered copies, written back at the end; `take` of
        # whole rows costs half of indexing `[active, :n]`).
        coactivity = self.coactivity.take(active, axis=0)[:, :n]
        plasticity = self.plasticity.take(active, axis=0)[:, :n]
        # plasticity = max - (max - plasticity) * (1 - rate) ** elapsed, in place.
        recovery = (1.0 - p.plasticity_rate) ** (self.step_count - self.last_update[active])
        np.subtract(p.max_plasticity, plasticity, out=plasticity)
        plasticity *= recovery[:, None]
        np.subtract(p.max_plasticity, plasticity, out=plasticity)
        # delta = w_i (w_i w_j - C[i, j]); C += plasticity * delta; plasticity -= |delta|.
        w_active = weights[active][:, None]
        delta = w_active * weights
        delta -= coactivity
        delta *= w_active
        coactivity += plasticity * delta
        np.putmask(coactivity, self.blocked.take(active, axis=0)[:, :n], 0.0)
        np.abs(delta, out=delta)
        plasticity -= delta
        np.maximum(plasticity, 0.0, out=plasticity)
        self.coactivity[active, :n] = coactivity
        self.plasticity[active, :n] = plasticity
        self.last_update[active] = self.step_count
        if not allow_new_group:
            return None
        best = int(coactivity.argmax())
        if coactivity.flat[best] <= p.new_group_threshold:
            return None
        seed_row, seed_col = divmod(best, n)
        return self._form_group([int(active[seed_row]), seed_col])

    def _form_group(self, members: list[int]) -> np.ndarray:
        """Grows a group from a seed pair, one best candidate at a time, and records it."""
        p = self.params
        n = self.n_inputs
        c = self.coactivity[:n, :n]
        while len(members) < p.max_group_size:
            idx = np.asarray(members)
            score = 0.5 * (c[idx, :].mean(axis=0) + c[:, idx].mean(axis=1))
            score[self.blocked[idx, :n].any(axis=0)] = -1.0
            candidate = int(np.argmax(score))
            if score[candidate] < p.min_coactivity:
                break
            members.append(candidate)
        group = np.asarray(sorted(members), dtype=np.int64)
        self.add_membership(group)
        pairs = np.ix_(group, group)
        self.blocked[pairs] = True
        self.coactivity[pairs] = 0.0
        self.groups.append(group)
        return group

    def add_membership(self, inputs: np.ndarray) -> None:
        """Counts one more group for each of `inputs`, discounting their activity further."""
        self.memberships[inputs] += 1.0
        self.discount[inputs] = np.exp(-self.params.group_discount * self.memberships[inputs])

    def add_input(self, group: np.ndarray, siblings: np.ndarray) -> int:
        """Adds a created feature of `group` as a new input and returns its index.

        Args:
            group: Member inputs of the feature's group (its direct ancestors).
            siblings: Other features of the same group (never grouped with it).

        Returns:
            The new input's index.
        """
        q = self.n_inputs
        if q >= self.coactivity.shape[0]:
            raise RuntimeError(f"grouper capacity {self.coactivity.shape[0]} exhausted")
        self.n_inputs = q + 1
        ancestry = self.ancestors[group].any(axis=0)
        ancestry[group] = True
        self.ancestors[q] = ancestry
        self.level[q] = 1 + int(self.level[group].max())
        related = np.flatnonzero(ancestry)
        self.blocked[q, related] = True
        self.blocked[related, q] = True
        self.blocked[q, siblings] = True
        self.blocked[siblings, q] = True
        self.last_update[q] = self.step_count
        return q

    def state(self) -> dict[str, object]:
        """Arrays and counters that restore this grouper exactly."""
        return {
            "n_inputs": self.n_inputs,
            "step_count": self.step_count,
            "coactivity": self.coactivity,
            "plasticity": self.plasticity,
            "last_update": self.last_update,
            "memberships": self.memberships,
            "blocked": self.blocked,
            "ancestors": self.ancestors,
            "level": self.level,
            "groups": self.groups,
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.n_inputs = int(state["n_inputs"])  # type: ignore[arg-type]
        self.step_count = int(state["step_count"])  # type: ignore[arg-type]
        for name in ("coactivity", "plasticity", "last_update", "memberships"):
            setattr(self, name, np.array(state[name]))
        self.discount = np.exp(-self.params.group_discount * self.memberships)
        for name in ("blocked", "ancestors", "level"):
            setattr(self, name, np.array(state[name]))
        self.groups = [np.asarray(g, dtype=np.int64) for g in state["groups"]]  # type: ignore[attr-defined]

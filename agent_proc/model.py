"""The model: cause-effect transitions between situations, each with a count and a reward.

An entry says: in situation *context*, *cause* (an executed action channel, or no action) was
followed by situation *effect*, `count` times. The counts of a context and cause over all their
effects are the paper's frequentist transition probabilities, so a cause with several effects
(FrozenLake's slippery moves) is valued by how often each happens, not by its best or latest
one. Each (context, cause) pair also keeps the reward that came with its effects; its mean is
the pair's immediate reward value. The paper's reward trace is gone: the planner (`planner.py`)
links the transitions into multi-step plans, which credits reward to the steps that led to it.

Storage: per-pair arrays (situations x causes) for counts and rewards, and one flat array per
entry field, so the planner backs up every entry with one `bincount`. A dict finds the entry an
experience updates in O(1); a list per situation holds its entries, so one situation's
predictions gather only its own (as arrays kept until the situation gains an entry, since
building one from its list costs more than the rest of a prediction). The table is bounded by
`max_entries`: a full table forgets its rarest entries (`clean`), as the 2012 model forgot
rarely used ones.

What the planner divides by and compares with every sweep (each pair's max(count, 1) and mean
reward, each situation's departures) is kept as `record` goes, and derived afresh only when
the table is renumbered or restored: one step changes one pair, and deriving them for every
pair at every sweep cost 6 % of the agent's step on grid1d, 35,000 of its 543,000 instructions
(`Planner._sync` keeps its own per-pair terms the same way, from `touched`).
"""

from __future__ import annotations

import numpy as np

from .mathops import grow
from .params import AgentParams

__all__ = ["Model"]

INITIAL_CAPACITY = 256
"""Entries allocated at first; the table doubles from here up to `max_entries`."""
INITIAL_SITUATIONS = 64
"""Situation rows allocated at first (they grow with the situation table)."""


class Model:
    """The transition table: entries (context, cause, effect, count) and per-pair rewards."""

    def __init__(self, n_causes: int, params: AgentParams) -> None:
        """Starts empty, for `n_causes` causes (the action channels, then no action)."""
        self.params = params
        self.n_causes = n_causes
        self.size = 0
        """Entries in use."""
        cap = min(INITIAL_CAPACITY, params.max_entries)
        self.source = np.zeros(cap, dtype=np.int64)
        """context * n_causes + cause of each entry: the pair it belongs to."""
        self.effect = np.zeros(cap, dtype=np.int64)
        self.weight = np.zeros(cap)
        """How often each entry's effect followed its pair."""
        self.count = np.zeros((INITIAL_SITUATIONS, n_causes))
        """How often each cause was taken in each situation (the sum of its entries' weights)."""
        self.reward_sum = np.zeros((INITIAL_SITUATIONS, n_causes))
        """Sum of the rewards that came with each pair's effects."""
        self.tries = np.ones((INITIAL_SITUATIONS, n_causes))
        """max(count, 1): what a pair's sums are divided by."""
        self.mean_reward = np.zeros((INITIAL_SITUATIONS, n_causes))
        """reward_sum / tries: each pair's immediate reward value."""
        self.departures = np.zeros(INITIAL_SITUATIONS)
        """How often each situation was left by a counted cause (the sum of its counts; not
        `Situations.visits`, which counts every step spent there)."""
        self.touched: list[int] = []
        """Situations added or recorded since the planner last read this list (it clears it)."""
        self.generation = 0
        """Counts renumbered or restored: a reader's per-pair terms must be derived afresh."""
        self._index: dict[tuple[int, int], int] = {}
        self._of_situation: list[list[int]] = []
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = []
        """Per situation, `row`'s arrays, or None until asked for since its last new entry."""
        self._pairs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        """Per pair asked for by `predict` since its last new entry, its effects and entries."""
        self._branches = np.zeros(INITIAL_SITUATIONS, dtype=bool)
        """Per situation, whether some cause there has had several effects (`branches`)."""

    @property
    def n_situations(self) -> int:
        """Situations with a row in the table."""
        return len(self._of_situation)

    def add_situation(self) -> None:
        """Makes room for one more situation (the next index of the situation table)."""
        s = len(self._of_situation)
        if s >= self.count.shape[0]:
            self.count = grow(self.count, s + 1)
            self.reward_sum = grow(self.reward_sum, s + 1)
            self.tries = grow(self.tries, s + 1)
            self.mean_reward = grow(self.mean_reward, s + 1)
            self.departures = grow(self.departures, s + 1)
            self._branches = grow(self._branches, s + 1)
        self.tries[s] = 1.0
        self.touched.append(s)
        self._of_situation.append([])
        self._rows.append(None)

    def record(self, context: int, cause: int, reward: float, effect: int) -> int:
        """Counts one experience: `cause` in `context` was followed by `effect` and `reward`.

        Returns:
            The index of the entry that was updated or created.
        """
        pair = context * self.n_causes + cause
        entry = self._index.get((pair, effect))
        if entry is None:
            if self.size >= self.params.max_entries:
                self.clean()
            entry = self.size
            if entry >= self.source.shape[0]:
                limit = self.params.max_entries
                self.source = grow(self.source, entry + 1, limit=limit)
                self.effect = grow(self.effect, entry + 1, limit=limit)
                self.weight = grow(self.weight, entry + 1, limit=limit)
            self.source[entry] = pair
            self.effect[entry] = effect
            self.size = entry + 1
            self._index[(pair, effect)] = entry
            self._of_situation[context].append(entry)
            self._rows[context] = None
            self._pairs.pop(pair, None)
            if self.count[context, cause] > 0.0:  # tried before, with another effect
                self._branches[context] = True
        self.weight[entry] += 1.0
        count = self.count[context, cause] + 1.0
        reward_sum = self.reward_sum[context, cause] + reward
        self.count[context, cause] = self.tries[context, cause] = count
        self.reward_sum[context, cause] = reward_sum
        self.mean_reward[context, cause] = reward_sum / count
        self.departures[context] += 1.0
        self.touched.append(context)
        return entry

    def entries_of(self, context: int) -> np.ndarray:
        """The entries whose context is `context` (shared: not to be written)."""
        return self.row(context)[0]

    def row(self, context: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The entries whose context is `context`, each one's cause and its effect.

        The arrays are shared until the situation gains an entry: they are not to be written.
        """
        arrays = self._rows[context]
        if arrays is None:
            entries = np.array(self._of_situation[context], dtype=np.int64)
            causes = self.source[entries] - context * self.n_causes
            arrays = self._rows[context] = (entries, causes, self.effect[entries])
        return arrays

    def branches(self, context: int | None = None) -> np.ndarray:
        """Whether some cause in `context` (None: in each situation) has had several effects.

        Such a situation is stochastic or aliased, so one try of a cause there tells little.
        Kept as entries are made (a new effect of a pair already tried), and derived afresh
        from the entries whenever they are renumbered.
        """
        if context is not None:
            return self._branches[context]
        return self._branches[: self.n_situations]

    def predict(self, context: int, cause: int) -> tuple[np.ndarray, np.ndarray]:
        """What `cause` in `context` leads to: (effects, probabilities summing to 1).

        Empty for a pair never tried.
        """
        pair = context * self.n_causes + cause
        arrays = self._pairs.get(pair)
        if arrays is None:
            entries, causes, effects = self.row(context)
            mine = causes == cause
            arrays = self._pairs[pair] = (effects[mine], entries[mine])
        effects, entries = arrays
        return effects, self.weight[entries] / self.count[context, cause]

    def clean(self) -> None:
        """Forgets the rarest entries of a full table, down to `clean_fraction` of its bound.

        A pair's count and reward sum shrink with the weight it loses, so its mean reward stays.
        """
        n = self.size
        target = int(self.params.clean_fraction * self.params.max_entries)
        if n <= target:
            return
        order = np.argsort(-self.weight[:n], kind="stable")
        keep = np.zeros(n, dtype=bool)
        keep[order[:target]] = True
        self._compact(keep)

    def keep_situations(self, remap: np.ndarray) -> None:
        """Renumbers situations by `remap` (old index -> new, -1: forgotten).

        Every entry from or to a forgotten situation is dropped (`Situations.keep` forgot it).
        """
        n = self.size
        C = self.n_causes
        keep = (remap[self.source[:n] // C] >= 0) & (remap[self.effect[:n]] >= 0)
        kept_rows = np.flatnonzero(remap >= 0)
        k = kept_rows.size
        self.count[:k] = self.count[kept_rows]
        self.reward_sum[:k] = self.reward_sum[kept_rows]
        self.count[k:] = 0.0
        self.reward_sum[k:] = 0.0
        source = self.source[:n]
        self.source[:n] = remap[source // C].clip(0) * C + source % C
        self.effect[:n] = remap[self.effect[:n]].clip(0)
        self._of_situation = [[] for _ in range(k)]
        self._compact(keep)

    def _compact(self, keep: np.ndarray) -> None:
        """Keeps the entries marked in `keep`, in order, and rebuilds the lookups and counts."""
        n = self.size
        C = self.n_causes
        kept = np.flatnonzero(keep)
        k = kept.size
        for name in ("source", "effect", "weight"):
            array = getattr(self, name)
            array[:k] = array[kept]
            array[k:n] = 0
        self.size = k
        rows = self.count.shape[0]
        old = self.count.copy()
        self.count[:] = np.bincount(
            self.source[:k], weights=self.weight[:k], minlength=rows * C
        ).reshape(rows, C)
        ratio = np.divide(self.count, old, out=np.zeros_like(old), where=old > 0)
        self.reward_sum *= ratio
        self._rebuild()

    def _derive(self) -> None:
        """`tries`, `mean_reward` and `departures` from the counts (kept as `record` goes)."""
        np.maximum(self.count, 1.0, out=self.tries)
        np.divide(self.reward_sum, self.tries, out=self.mean_reward)
        np.add.reduce(self.count, axis=1, out=self.departures)
        self.generation += 1

    def _rebuild(self) -> None:
        """The entry lookup and the per-situation lists, from the entry arrays."""
        k = self.size
        source = self.source[:k].tolist()
        effect = self.effect[:k].tolist()
        self._index = {(p, e): i for i, (p, e) in enumerate(zip(source, effect, strict=True))}
        lists: list[list[int]] = [[] for _ in range(len(self._of_situation))]
        for i, p in enumerate(source):
            lists[p // self.n_causes].append(i)
        self._of_situation = lists
        self._rows = [None] * len(lists)
        self._pairs = {}
        ns = len(lists)
        entries = np.bincount(self.source[:k] // self.n_causes, minlength=ns)[:ns]
        self._branches[:] = False
        self._branches[:ns] = entries > np.count_nonzero(self.count[:ns], axis=1)
        self._derive()

    def state(self) -> dict[str, object]:
        """Arrays that restore this table exactly."""
        n, s = self.size, self.n_situations
        return {
            "size": n,
            "situations": s,
            "source": self.source[:n],
            "effect": self.effect[:n],
            "weight": self.weight[:n],
            "count": self.count[:s],
            "reward_sum": self.reward_sum[:s],
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        n = int(state["size"])  # type: ignore[call-overload]
        s = int(state["situations"])  # type: ignore[call-overload]
        cap = max(min(INITIAL_CAPACITY, self.params.max_entries), n)
        for name, dtype in (("source", np.int64), ("effect", np.int64), ("weight", np.float64)):
            full = np.zeros(cap, dtype=dtype)
            full[:n] = np.asarray(state[name], dtype=dtype)
            setattr(self, name, full)
        rows = max(INITIAL_SITUATIONS, s)
        for name in ("count", "reward_sum"):
            full = np.zeros((rows, self.n_causes))
            full[:s] = np.asarray(state[name], dtype=np.float64).reshape(s, self.n_causes)
            setattr(self, name, full)
        self.tries = np.ones((rows, self.n_causes))
        self.mean_reward = np.zeros((rows, self.n_causes))
        self.departures = np.zeros(rows)
        self._branches = np.zeros(rows, dtype=bool)
        self.size = n
        self._of_situation = [[] for _ in range(s)]
        self._rebuild()

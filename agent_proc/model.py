"""The model: a table of cause-effect transitions, each with a count and a reward value.

An entry says: in working-memory *context*, attending to (or executing) *cause* was followed by
the feature activity *effect*. Matching is by angle between contexts and exact for causes. The
count says how often the transition was seen; the reward value is the trace-discounted reward
that followed it, learned at a rate that starts at 1 and settles at 0.1. A new entry's value
starts at the reward that came with its effect: the trace credits it only `reward_trace_length`
steps later, and a neutral 0 in the meantime made a transition that had just been punished
look like an improvement, so the agent repeated it (in Taxi, an illegal pickup a dozen times in
a row).

Storage is column-per-entry (features x entries), so matching a sparse state against every
entry gathers only the state's non-zero rows. Capacity doubles up to `max_entries`; cleaning
(count -= 1/count, drop what reaches zero) keeps the table, and memory, bounded on long runs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .mathops import angle_similarity, grow
from .params import AgentParams

__all__ = ["Model", "Prediction"]

INITIAL_CAPACITY = 64
"""Entries allocated at first; the table doubles from here."""
RATE_FLOOR = 0.1
"""Long-run learning rate of effects and reward values (2012: rate = 0.9 / count + 0.1)."""


def _sparse(state: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The non-zero features of the first `n` of `state` and their values."""
    nz = state[:n].nonzero()[0]
    return nz, state[nz]


def _head(nz: np.ndarray, values: np.ndarray) -> int:
    """The strongest feature of a sparse state (`values` at `nz`); 0 for an empty state."""
    return int(nz[values.argmax()]) if nz.size else 0


class Prediction(NamedTuple):
    """A working-memory state, in sparse form, with the entries headed by its strongest feature.

    Deliberation matches it (`Model.similarity`) against the candidates that could win; the next
    step's `Model.train`, whose context is that same state, reuses it to find the entry to
    update without scanning the table again.
    """

    version: int
    """`Model.version` when it was made: valid only while the table is unchanged."""
    head: int
    """The feature whose entries were matched (the attended feature)."""
    active: np.ndarray
    """Indices of the state's non-zero features."""
    values: np.ndarray
    """The state's values there."""
    norm: float
    """The state's Euclidean norm."""
    entries: np.ndarray
    """Entries headed by `head` (see `Model.candidates`)."""


class Model:
    """The cause-effect transition table with reward credit along a trace."""

    def __init__(self, n_capacity: int, params: AgentParams) -> None:
        """Starts empty, for states of up to `n_capacity` features."""
        self.params = params
        self.size = 0
        cap = min(INITIAL_CAPACITY, params.max_entries)
        self.contexts = np.zeros((n_capacity, cap))
        self.effects = np.zeros((n_capacity, cap))
        self.context_norm = np.zeros(cap)
        self.cause = np.zeros(cap, dtype=np.int64)
        self.head = np.zeros(cap, dtype=np.int64)
        """The strongest feature of each context: the feature attended when it was recorded."""
        self.key_base = n_capacity
        self.key = np.zeros(cap, dtype=np.int64)
        """cause * key_base + head: one comparison finds the entries an experience can update."""
        self.count = np.zeros(cap)
        self.value = np.zeros(cap)
        length = params.reward_trace_length
        weights = params.reward_trace_decay ** np.arange(length, dtype=np.float64)
        self.trace_weights = weights / weights.sum()
        """Weight of the reward `age` steps after a transition, normalised to sum to 1."""
        self.trace_entries = np.full(length, -1, dtype=np.int64)
        """The last `length` trained entries, oldest first (-1: none or cleaned away)."""
        self.trace_rewards = np.zeros(length)
        self.steps_since_clean = 0
        self.version = 0
        """Counts changes to the table, so a stale `Prediction` is never reused."""

    def candidates(self, head: int) -> np.ndarray:
        """Entries whose context is headed by feature `head`, the ones a prediction can use.

        A context holds the feature attended at its time at full strength and older ones
        faded, so contexts headed by another feature lie far off in angle. Matching only the
        entries that share the current head keeps each step's cost proportional to the entries
        relevant to it, not to the whole table.
        """
        return (self.head[: self.size] == head).nonzero()[0]

    def match(self, state: np.ndarray, n: int, entries: np.ndarray) -> np.ndarray:
        """Angle similarity of `state` to the contexts of `entries`: each prediction's strength.

        Args:
            state: A vector over the first `n` features (working memory or feature activity).
            n: Features in use.
            entries: Indices of the entries to match (see `candidates`).

        Returns:
            One similarity in [0, 1] per entry.
        """
        nz, values = _sparse(state, n)
        return self._similarity(nz, values, float(np.sqrt(values @ values)), entries)

    def predict(self, state: np.ndarray, n: int, head: int | None = None) -> Prediction:
        """`state` and the entries headed by `head`, ready to match (see `Prediction`).

        `head` defaults to the state's strongest feature (for working memory, the attended one).
        """
        nz, values = _sparse(state, n)
        if head is None:
            head = _head(nz, values)
        norm = float(np.sqrt(values @ values))
        return Prediction(self.version, head, nz, values, norm, self.candidates(head))

    def similarity(self, prediction: Prediction, entries: np.ndarray) -> np.ndarray:
        """Angle similarity of the prediction's state to the contexts of `entries`."""
        return self._similarity(prediction.active, prediction.values, prediction.norm, entries)

    def _similarity(
        self, nz: np.ndarray, values: np.ndarray, norm: float, entries: np.ndarray
    ) -> np.ndarray:
        """Angle similarity of the sparse state (`values` at `nz`, norm `norm`) to `entries`."""
        dots = values @ self.contexts[nz[:, None], entries]
        return angle_similarity(dots, norm * self.context_norm[entries])

    def train(
        self,
        context: np.ndarray,
        cause: int,
        effect: np.ndarray,
        reward: float,
        n: int,
        prediction: Prediction | None = None,
    ) -> int:
        """Records one experience and credits reward along the trace.

        Args:
            context: Working memory when the cause happened.
            cause: The attended or executed feature.
            effect: The feature activity that followed.
            reward: The reward that came with `effect`.
            n: Features in use.
            prediction: Optionally, `predict(context, ...)` made since the table last changed;
                it spares matching the context again.

        Returns:
            The index of the entry that was updated or created.
        """
        p = self.params
        if (
            prediction is None
            or prediction.version != self.version
            or _head(prediction.active, prediction.values) != prediction.head
        ):
            prediction = self.predict(context, n)
        norm = prediction.norm
        entry = -1
        entries = prediction.entries
        same = entries[self.cause[entries] == cause]
        if same.size:
            similarity = self.similarity(prediction, same)
            best = int(similarity.argmax())
            if similarity[best] > p.context_match:
                entry = int(same[best])
        if entry < 0:
            entry = self._add(context, norm, cause, effect, n, reward)
        else:
            self.count[entry] += 1.0
            rate = (1.0 - RATE_FLOOR) / self.count[entry] + RATE_FLOOR
            column = self.effects[:n, entry]
            column += rate * (effect[:n] - column)
        self._credit(entry, reward)
        self.version += 1
        self.steps_since_clean += 1
        if self.size >= p.max_entries or self.steps_since_clean >= p.clean_interval:
            self.clean()
        return entry

    def _add(
        self,
        context: np.ndarray,
        norm: float,
        cause: int,
        effect: np.ndarray,
        n: int,
        reward: float,
    ) -> int:
        """Appends a new entry with count 1, valued at the reward that came with its effect."""
        e = self.size
        limit = self.params.max_entries
        if e >= self.cause.shape[0]:
            self.contexts = grow(self.contexts, e + 1, axis=1, limit=limit)
            self.effects = grow(self.effects, e + 1, axis=1, limit=limit)
            for name in ("context_norm", "cause", "head", "key", "count", "value"):
                setattr(self, name, grow(getattr(self, name), e + 1, limit=limit))
        self.contexts[:n, e] = context[:n]
        self.head[e] = int(np.argmax(context[:n]))
        self.key[e] = cause * self.key_base + self.head[e]
        self.effects[:n, e] = effect[:n]
        self.context_norm[e] = norm
        self.cause[e] = cause
        self.count[e] = 1.0
        self.value[e] = reward
        self.size = e + 1
        return e

    def _credit(self, entry: int, reward: float) -> None:
        """Pushes (entry, reward) on the trace and credits the entry `length` steps back.

        The credited entry receives the discounted mean of the rewards that followed it, and its
        reward value moves toward that credit at its learning rate.
        """
        entries, rewards = self.trace_entries, self.trace_rewards
        entries[:-1] = entries[1:]
        rewards[:-1] = rewards[1:]
        entries[-1] = entry
        rewards[-1] = reward
        oldest = int(entries[0])
        if oldest >= 0:
            credit = float(self.trace_weights @ rewards)
            rate = (1.0 - RATE_FLOOR) / self.count[oldest] + RATE_FLOOR
            self.value[oldest] += rate * (credit - self.value[oldest])

    def clean(self) -> None:
        """Forgets rarely used entries: count -= 1/count, entries at zero are dropped.

        A routine cleaning makes one pass. A full table also drops its least-counted entries
        until it holds `clean_fraction` of `max_entries`, so there is room to learn again; as
        c - 1/c is increasing, that is the set repeated passes would drop first.
        """
        p = self.params
        E = self.size
        count = self.count[:E]
        count -= 1.0 / count
        keep = count > 1e-9
        target = int(p.clean_fraction * p.max_entries)
        if E >= p.max_entries and keep.sum() > target:
            order = np.argsort(-np.where(keep, count, -np.inf), kind="stable")
            keep[:] = False
            keep[order[:target]] = True
        kept = np.flatnonzero(keep)
        remap = np.full(E, -1, dtype=np.int64)
        remap[kept] = np.arange(kept.size)
        k = kept.size
        self.contexts[:, :k] = self.contexts[:, kept]
        self.effects[:, :k] = self.effects[:, kept]
        self.contexts[:, k:E] = 0.0
        self.effects[:, k:E] = 0.0
        for name in ("context_norm", "cause", "head", "key", "count", "value"):
            array = getattr(self, name)
            array[:k] = array[kept]
            array[k:E] = 0
        valid = self.trace_entries >= 0
        self.trace_entries[valid] = remap[self.trace_entries[valid]]
        self.size = k
        self.version += 1
        self.steps_since_clean = 0

    def state(self) -> dict[str, object]:
        """Arrays and counters that restore this model exactly."""
        E = self.size
        return {
            "size": E,
            "capacity": int(self.cause.shape[0]),
            "contexts": self.contexts[:, :E],
            "effects": self.effects[:, :E],
            "context_norm": self.context_norm[:E],
            "cause": self.cause[:E],
            "head": self.head[:E],
            "count": self.count[:E],
            "value": self.value[:E],
            "trace_entries": self.trace_entries,
            "trace_rewards": self.trace_rewards,
            "steps_since_clean": self.steps_since_clean,
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned, at the same capacity."""
        E = int(state["size"])  # type: ignore[arg-type]
        cap = int(state["capacity"])  # type: ignore[arg-type]
        n_cap = self.contexts.shape[0]
        self.size = E
        for name in ("contexts", "effects"):
            full = np.zeros((n_cap, cap))
            full[:, :E] = state[name]
            setattr(self, name, full)
        for name, dtype in (
            ("context_norm", np.float64),
            ("cause", np.int64),
            ("head", np.int64),
            ("count", np.float64),
            ("value", np.float64),
        ):
            full = np.zeros(cap, dtype=dtype)
            full[:E] = state[name]
            setattr(self, name, full)
        self.key = self.cause * self.key_base + self.head
        self.trace_entries = np.array(state["trace_entries"], dtype=np.int64)
        self.trace_rewards = np.array(state["trace_rewards"], dtype=np.float64)
        self.steps_since_clean = int(state["steps_since_clean"])  # type: ignore[arg-type]
        self.version += 1

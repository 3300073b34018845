"""Situations: the discrete states the cause-effect model is built on, found by angle.

The paper matches "the current state (either the working memory or the feature activity in its
entirety)" against the model. Here the current state is the sensed part of the feature activity
(the sensors and basic features, the paper's level-0 features, with every graded sensor that
angle would blur replaced by its bins, `discretiser.py`) and it is matched by the same rule the
feature creator uses for features: a state within `context_match` angle similarity of
a known situation *is* that situation; a state farther from all of them becomes a new one. The
situations tile only the part of the sensor space the agent visits: one-hot worlds get exactly
their cells, camera worlds a few dozen views.

Working memory and the created features are left out of the situation, as measured
(in-process, 30,000 steps, 2 seeds): adding the created features splits each state by the
recent past they carry (grid1d 1,413 situations instead of 9, score 0.65 instead of 0.88; Taxi
13,876 instead of 704, score -0.17 instead of +0.017), and so does working memory, which holds
the attended features of the last few steps. Those parts keep their jobs (attention and
reaction, see `agent.py`); the situation is what the model's transitions link up. Only where
the reward shows that a situation lumps states that the created features tell apart does one of
those features join it, as a distinction channel beside the sensed state (`distinctions.py`).

Matching first looks the exact vector up (one-hot worlds repeat their vectors exactly), then
compares it with every prototype in one product and takes the oldest one within the angle.
Prototypes never move and newer ones never take a state from an older one, so a vector maps to
the same situation for the agent's whole life (and after a checkpoint's restore, which does not
carry the lookup cache).
"""

from __future__ import annotations

import numpy as np

from .mathops import HALF_PI, grow, widen
from .params import AgentParams

__all__ = ["Situations"]

INITIAL_CAPACITY = 64
"""Situations allocated at first; the table doubles from here up to `max_situations`."""
MAX_CACHED = 1 << 16
"""Exact vectors remembered for lookup; the cache is emptied when it reaches this (camera worlds
never repeat a vector exactly, so it would otherwise grow without bound)."""


class Situations:
    """Prototypes of the sensed states the agent has visited, and the lookup of the current one."""

    def __init__(self, n_inputs: int, params: AgentParams) -> None:
        """Starts with no situations, for sensed states of `n_inputs` values."""
        self.n_inputs = n_inputs
        self.n_distinctions = 0
        """Distinction channels in use (`distinctions.py`): created features situations hold."""
        self.size = 0
        self.min_cosine = float(np.cos((1.0 - params.context_match) * HALF_PI))
        """Cosine at the matching angle: at or above it a state is a known situation."""
        self.limit = params.max_situations
        cap = min(INITIAL_CAPACITY, self.limit)
        self.prototypes = np.zeros((cap, n_inputs))
        """The first state of each situation, one row each."""
        self.distinctions = np.zeros((cap, params.max_distinctions))
        """The distinction channels of that first state (0 for a channel added after it)."""
        self.norms = np.zeros(cap)
        self.visits = np.zeros(cap)
        """Steps spent in each situation."""
        self._cache: dict[bytes, int] = {}
        self.recalled = False
        """Whether the last `match` met its state before: found it in the exact-state cache."""

    def match(self, state: np.ndarray, values: np.ndarray | None = None) -> tuple[int, bool]:
        """The situation of `state` (`n_inputs` values in [0, 1]), and whether it is new.

        `values` holds the distinction channels' values (its first `n_distinctions` are read; None:
        all 0). A full table (`max_situations`) must be cleaned (`keep`) before a new situation
        fits; `full` says when.
        """
        values = np.zeros(self.n_distinctions) if values is None else values[: self.n_distinctions]
        key = state.tobytes() + values.tobytes()
        found = self._cache.get(key)
        self.recalled = found is not None
        if found is None:
            found = self._nearest(state, values)
            if found < 0:
                found = self._add(state, values)
                new = True
            else:
                new = False
            if len(self._cache) >= MAX_CACHED:
                self._cache.clear()
            self._cache[key] = found
        else:
            new = False
        self.visits[found] += 1.0
        return found, new

    @property
    def full(self) -> bool:
        """True when no new situation fits until `keep` forgets some."""
        return self.size >= self.limit

    def _nearest(self, state: np.ndarray, values: np.ndarray) -> int:
        """The oldest known situation within the matching angle of `state`, or -1."""
        n = self.size
        if n == 0:
            return -1
        square = float(state @ state)
        if values.size:
            square += float(values @ values)
        norm = np.sqrt(square)
        if norm == 0.0:  # nothing sensed: only the empty situation matches, by exact lookup
            return -1
        cosine = self.prototypes[:n] @ state
        if values.size:
            cosine += self.distinctions[:n, : values.size] @ values
        cosine /= np.maximum(self.norms[:n], 1e-300) * norm
        close = cosine >= self.min_cosine
        first = int(close.argmax())
        return first if close[first] else -1

    def _add(self, state: np.ndarray, values: np.ndarray) -> int:
        s = self.size
        if s >= self.prototypes.shape[0]:
            for name in ("prototypes", "distinctions", "norms", "visits"):
                setattr(self, name, grow(getattr(self, name), s + 1, limit=self.limit))
        self.prototypes[s] = state
        square = state @ state
        if values.size:
            self.distinctions[s, : values.size] = values
            square += values @ values
        self.norms[s] = np.sqrt(square)
        self.size = s + 1
        return s

    def add_distinction(self) -> None:
        """One more distinction channel from the next match on (0 in every situation so far)."""
        if self.n_distinctions >= self.distinctions.shape[1]:
            raise ValueError(
                f"Situations: all {self.distinctions.shape[1]} distinction channels in use"
            )
        self.n_distinctions += 1
        self._cache.clear()

    def widen(self, n_inputs: int) -> None:
        """Sensed states are `n_inputs` long from now on (the new entries are 0 in the old)."""
        self.prototypes = widen(self.prototypes, n_inputs, axis=1)
        self.n_inputs = n_inputs
        self._cache.clear()

    def keep(self, kept: np.ndarray) -> None:
        """Forgets every situation not in `kept` (sorted indices).

        The kept ones are renumbered 0..len(kept)-1 in order, as the model and planner do.
        """
        k = kept.size
        for name in ("prototypes", "distinctions", "norms", "visits"):
            array = getattr(self, name)
            array[:k] = array[kept]
            array[k : self.size] = 0
        self.size = k
        self._cache.clear()

    def state(self) -> dict[str, object]:
        """Arrays that restore this table exactly (the lookup cache is rebuilt as it goes)."""
        n = self.size
        return {
            "size": n,
            "prototypes": self.prototypes[:n],
            "n_distinctions": self.n_distinctions,
            "distinctions": self.distinctions[:n],
            "visits": self.visits[:n],
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        n = int(state["size"])  # type: ignore[call-overload]
        prototypes = np.asarray(state["prototypes"], dtype=np.float64).reshape(n, self.n_inputs)
        cap = max(min(INITIAL_CAPACITY, self.limit), n)
        self.prototypes = np.zeros((cap, self.n_inputs))
        self.prototypes[:n] = prototypes
        self.n_distinctions = int(state.get("n_distinctions", 0))  # type: ignore[call-overload]
        self.distinctions = np.zeros((cap, self.distinctions.shape[1]))
        if self.n_distinctions:
            distinctions = np.asarray(state["distinctions"], dtype=np.float64).reshape(n, -1)
            self.distinctions[:n, : distinctions.shape[1]] = distinctions
        self.norms = np.zeros(cap)
        squares = (prototypes * prototypes).sum(axis=1)
        if self.n_distinctions:
            squares += (self.distinctions[:n] * self.distinctions[:n]).sum(axis=1)
        self.norms[:n] = np.sqrt(squares)
        self.visits = np.zeros(cap)
        self.visits[:n] = np.asarray(state["visits"], dtype=np.float64)
        self.size = n
        self._cache.clear()

"""Distinctions: created features that tell apart states the sensors alias, found by the reward.

The situation is the sensed state (`situations.py`), so two states that look the same, such as a
corridor's junction reached after a cue to go left and after a cue to go right, are one
situation, and no plan over situations can take a different action in each. The created features
can tell them apart: their inputs hold the previous step's features, so a feature of a group of
those is a feature of what came before (the paper's hierarchy). Adding every created feature to
the situation splits every state by its recent past (`situations.py` gives the cost); this adds
one only where the reward shows that the situation lumps states.

How: each time a pair (situation, cause) gets its reward, the surprise (the reward less the
pair's recent rewards, a running average at `RECENT_RATE`) is set against the created features'
activity at the step the pair's situation was matched, per cause. The recent rewards, not the
pair's mean over its life: once a distinction splits a situation, the old situation keeps the
states the distinction does not mark, and its life-long mean, the mixture, would go on being
surprised by them. Every `distinction_samples` surprises of a cause, each feature splits them
into those while it was active and the rest. The feature whose split is widest, in standard
errors (Welch's t), becomes a distinction if it is at least `distinction_split` wide and the
feature's activity correlates with the surprises by `MIN_CORRELATION`: one more channel of every
situation from the next step on (`Situations.match`), holding that feature's activity in the
step's inputs, which are the previous step's features, so the situation is known before the
choice. After a distinction the split situations settle (`SETTLE`) before the sums start again;
a cause's sums also start again after `WINDOW` judgements with no distinction, so a weak effect
never grows significant with time.

Measured, BECCA in-process. On the cue task of `tests/agent/test_distinctions.py` (a cue, then a
`go` step that looks the same after either cue; only the action that matches the cue is
rewarded), 12,000 steps, the share of `go` steps done right in the last quarter, seeds 0-4:
1.000, 1.000, 0.976, 0.995, 1.000 with distinctions (the first chosen at steps 3,900-4,800), and
0.48-0.51 with `max_distinctions=0`: the situations alone are blind to the cue. Seeds 5-9, not
looked at while it was built: 0.491, 1.000, 1.000, 1.000, 0.496 (0.48-0.51 without). As the
suite runs it (`cue`, 30,000 steps, the world's seed the agent's, seeds 0-4): +0.182 a step,
normalised 0.54, against -0.001 without (the per-seed figures are in `world_procs/recall/cue.py`).
Where it fails, the split is right but the situation that keeps the states the distinction does
not mark keeps the mixture's statistics too, and with them the mixture's answer. On the suite's
24 other tasks, seeds 0-4 at 30,000 steps, one distinction was chosen in 120 runs
(MountainCarContinuous, seed 4: +0.0076 against +0.0078 without), and every other run equals
the agent's without distinctions to the last digit: where rewards follow the situation and cause
(grid1d, Taxi) the surprise is 0 after a pair's first reward; where they are chance
(FrozenLake's slides, Blackjack's cards, grid1d's jumps) no created feature splits them
clearly. Judged by correlation alone (0.5, over all time), grid1d chose three distinctions on
seed 0 (score 0.869 against 0.892), Acrobot one, MountainCarContinuous and
CliffWalkingSlippery four each.
"""

from __future__ import annotations

import numpy as np

from .mathops import grow
from .params import AgentParams

__all__ = ["DistinctionFinder"]

RECENT_RATE = 0.1
"""Weight of each new reward in a pair's running average (about its last ten rewards)."""
INITIAL_SITUATIONS = 64
"""Situation rows of the running averages allocated at first (they grow as situations come)."""
SETTLE = 5
"""Rewards, in `distinction_samples`, that pass after a distinction is chosen before the sums
start again: the situations it splits start with no rewards and their averages need time to
settle, and their first surprises, all marked by features that repeat the distinction, would be
taken for a second aliasing."""
MIN_SIDE = 50.0
"""Rewards a feature must have been active for, and inactive for, before it may split them:
fewer, and a few rare large rewards (a fall off CliffWalking's cliff) could line up with it."""
MIN_GAP = 0.05
"""Smallest difference between the mean surprises with and without a feature that counts, in
reward units (a twentieth of the reward's half range)."""
MIN_CORRELATION = 0.3
"""Correlation with the surprises a feature must also reach: a tenth of their spread explained.
A split many standard errors wide but this weak is the wobble of the running averages
themselves (grid1d's random jumps), not states lumped together."""
WINDOW = 10
"""Judgements, each `distinction_samples` surprises apart, over which a cause's sums run before
they start again when nothing was chosen: a weak effect never grows significant with time."""
MIN_VARIANCE = 1e-6
"""Variance (reward units squared) a split's standard error never falls below."""


class DistinctionFinder:
    """Per cause, running sums of the reward's surprise against each created feature."""

    def __init__(self, n_causes: int, n_base: int, capacity: int, params: AgentParams) -> None:
        """Watches the inputs `n_base..capacity-1` (the created features) for `n_causes` causes."""
        self.n_base = n_base
        self.limit = params.max_distinctions
        self.samples = params.distinction_samples
        self.threshold = params.distinction_split
        width = capacity - n_base
        self.recent = np.zeros((INITIAL_SITUATIONS, n_causes))
        """Each pair's running average reward."""
        self.rewarded = np.zeros((INITIAL_SITUATIONS, n_causes), dtype=bool)
        """Whether each pair has had a reward (its first one only starts its average)."""
        self.totals = np.zeros((n_causes, 3))
        """Per cause: the surprises counted, their sum, and the sum of their squares."""
        self.sums = np.zeros((n_causes, 4, width))
        """Per cause and created feature: the sums of activity, surprise * activity, surprise
        squared * activity, and activity squared (one array, so a reward adds to it at once)."""
        self._pending = np.zeros(n_causes, dtype=np.int64)
        """Per cause, the surprises not yet added to the sums (at most `samples`)."""
        rows = self.samples if self.limit else 0  # with none to choose, nothing waits
        self._surprises = np.zeros((n_causes, rows))
        self._features = np.zeros((n_causes, rows, width))
        """Per cause, those surprises and the feature activities beside them: they are added a
        judgement's worth at a time, in a few products (one reward's own additions cost more,
        in numpy calls, than the rest of the finder). Allocated once, so the finder's memory is
        the same at every step."""
        self.inputs: list[int] = []
        """The chosen distinctions, as input indices, in the order they were chosen."""
        self.settling = 0
        """Rewards still to pass, after a distinction is chosen, before the sums start again."""

    @property
    def full(self) -> bool:
        """True once `max_distinctions` are chosen: nothing more is watched."""
        return len(self.inputs) >= self.limit

    def record(self, situation: int, cause: int, reward: float, features: np.ndarray) -> int | None:
        """Adds a pair's reward, with the created features active when its situation came.

        Args:
            situation: The pair's situation.
            cause: The pair's cause.
            reward: The reward that followed.
            features: The activity of the inputs `n_base..capacity-1` at the pair's step.

        Returns:
            The input index of a feature just chosen as a distinction, or None.
        """
        if situation >= self.recent.shape[0]:
            self.recent = grow(self.recent, situation + 1)
            self.rewarded = grow(self.rewarded, situation + 1)
        if not self.rewarded[situation, cause]:
            self.rewarded[situation, cause] = True
            self.recent[situation, cause] = reward
            return None
        surprise = reward - self.recent[situation, cause]
        self.recent[situation, cause] += RECENT_RATE * surprise
        if self.settling:
            self.settling -= 1
            return None
        k = self._pending[cause]
        self._surprises[cause, k] = surprise
        self._features[cause, k] = features
        self._pending[cause] = k + 1
        n = self.totals[cause, 0] + k + 1
        if n < self.samples or n % self.samples:
            return None
        self._add(cause)
        chosen = self._choose(cause)
        if chosen is None and n >= WINDOW * self.samples:  # judged afresh, not over all time
            self._restart(cause)
        return chosen

    def _add(self, cause: int) -> None:
        """Adds the surprises and activities not yet in `cause`'s sums to them."""
        k = self._pending[cause]
        if not k:
            return
        e, f = self._surprises[cause, :k], self._features[cause, :k]
        square = e * e
        self.totals[cause] += (e.size, e.sum(), square.sum())
        sums = self.sums[cause]
        sums[0] += f.sum(axis=0)
        sums[1] += e @ f
        sums[2] += square @ f
        sums[3] += (f * f).sum(axis=0)
        self._pending[cause] = 0

    def _choose(self, cause: int) -> int | None:
        """The feature that best splits `cause`'s surprises, if it splits them clearly enough."""
        n, total, total_sq = self.totals[cause]
        on, product, product_sq, activity_sq = self.sums[cause]
        # Each feature splits the surprises into those while it was active and the rest
        # (weighted by its activity): their means, and the variance of each mean.
        off = n - on
        # a side under one sample is weak below, whatever it gives: the floor of 1 only keeps
        # its quotients finite (a floor of 1e-300 overflowed their squares)
        side_on, side_off = np.maximum(on, 1.0), np.maximum(off, 1.0)
        mean_on = product / side_on
        mean_off = (total - product) / side_off
        square_on = product_sq / side_on
        square_off = (total_sq - product_sq) / side_off
        error = np.maximum(square_on - mean_on**2, 0.0) / side_on
        error += np.maximum(square_off - mean_off**2, 0.0) / side_off
        gap = np.abs(mean_on - mean_off)
        # how far apart the two means are, in standard errors (Welch's t); the floor keeps a
        # split of two exact values finite
        split = gap / np.sqrt(error + MIN_VARIANCE / n)
        # and how much of the surprises' spread the feature accounts for (their correlation)
        spread = n * total_sq - total**2
        variance = n * activity_sq - on**2
        covariance = n * product - total * on
        correlation = np.abs(covariance) / np.sqrt(np.maximum(variance * spread, 1e-300))
        weak = (on < MIN_SIDE) | (off < MIN_SIDE) | (gap < MIN_GAP)
        split[weak | (correlation < MIN_CORRELATION)] = 0.0
        split[np.asarray(self.inputs, dtype=np.int64) - self.n_base] = 0.0
        best = int(split.argmax())
        if split[best] < self.threshold:
            return None
        chosen = self.n_base + best
        self.inputs.append(chosen)
        self.settling = SETTLE * self.samples
        self._restart(slice(None))
        return chosen

    def _restart(self, causes: int | slice) -> None:
        """Empties the sums of `causes` (one cause, or every one)."""
        self.totals[causes] = 0.0
        self.sums[causes] = 0.0
        self._pending[causes] = 0

    def keep_situations(self, kept: np.ndarray) -> None:
        """Forgets the pairs of every situation not in `kept`, renumbered as the table does."""
        inside = kept[kept < self.recent.shape[0]]  # rows past it never had a reward
        for name in ("recent", "rewarded"):
            array = getattr(self, name)
            moved = array[inside]
            array[:] = 0
            array[: inside.size] = moved

    def state(self, n_situations: int) -> dict[str, object]:
        """Arrays that restore this finder exactly.

        The rewards not yet in the sums are added to them first, here too (the judgements keep
        their count), so this finder and one restored from the state go on with the same sums.
        """
        for cause in range(self.totals.shape[0]):
            self._add(cause)
        rows = min(n_situations, self.recent.shape[0])
        return {
            "inputs": np.asarray(self.inputs, dtype=np.int64),
            "settling": self.settling,
            "recent": self.recent[:rows],
            "rewarded": self.rewarded[:rows],
            "totals": self.totals,
            "sums": self.sums,
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.inputs = [int(i) for i in np.asarray(state["inputs"], dtype=np.int64)]
        self.settling = int(state["settling"])  # type: ignore[call-overload]
        recent = np.asarray(state["recent"], dtype=np.float64).reshape(-1, self.totals.shape[0])
        rows = max(INITIAL_SITUATIONS, recent.shape[0])
        self.recent = np.zeros((rows, self.totals.shape[0]))
        self.recent[: recent.shape[0]] = recent
        self.rewarded = np.zeros((rows, self.totals.shape[0]), dtype=bool)
        self.rewarded[: recent.shape[0]] = np.asarray(state["rewarded"], dtype=bool).reshape(
            recent.shape
        )
        for name in ("totals", "sums"):
            array = np.asarray(state[name], dtype=np.float64)
            setattr(self, name, array.reshape(getattr(self, name).shape).copy())

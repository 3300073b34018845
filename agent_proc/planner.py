"""Planning: linking the model's transitions into multi-step plans (the paper's figure 3).

The paper: "once the number and density of the path segments grow sufficiently high, it becomes
possible for BECCA to make multi-step plans by linking several segments together". Each
situation s gets a value V(s), and each cause c in it a value

    Q(s, c) = mean reward(s, c) + bonus(s, c) + discount * sum over effects e of p(e | s, c) V(e)

with V(s) = max over c of Q(s, c): value iteration over the model, with p the model's
frequencies. Backups are bounded: each step sweeps at most `planning_budget` entries, all of a
small model at once, a large one over several steps (a rolling sweep), and always backs up
the current situation exactly, so the choice made now uses the newest values around it.

Exploration is optimism (R-max, with the reward scale learned): a cause tried fewer than
`known_count` times in a situation is valued as if it paid the best reward seen so far (at
least 0, "nothing happens") forever, so the agent tries every cause of every situation it
reaches and plans its way to the ones it has not tried. Measured in-process over 2 seeds at
30,000 steps: optimism at the best reward seen, rather than at the largest possible reward 1,
is what lets CartPole balance (-0.005 against -0.008 to -0.015: an agent promised +1 forever by
every rare state drives the pole into them) and loses nothing elsewhere (CliffWalking +0.062,
the oracle's score; Taxi +0.017; FrozenLake +0.013; grid2d 0.85; arm1d 1.00; image1d 0.85).
`novelty_bonus` adds a count-based bonus for causes tried few times.

Optimism's cost in MountainCar, measured and left as it is: at the end of seed 0's run an
untried cause of a bin the car had reached 3 times in 30,000 steps was still promised the flag
every step (99), and the least chance of getting there lifted every plan (the planner's mean
value +1.6 over the last quarter, the return the agent then collected -0.8). Each fix tried cost
other tasks more than it gave (30,000 steps in-process, seeds 0-4 unless said): promising no
more than the best return collected over 459 steps (the best reward once at least), with the
fading hope on top, instead of the best reward forever (MountainCar -0.0067 to -0.0062, but Taxi
+0.0146 to +0.0124, visual_search +0.977 to +0.950, cue +0.182 to +0.139, Acrobot -0.0016 to
-0.0047; without the hope handeye fell from +0.879 to +0.2 on two seeds; promising that return's
rate forever, visual_search +0.928); optimism capped at 2 once a reward above 0 came
(MountainCar seeds 0-9 -0.0076 to -0.0057, Acrobot -0.0037 to -0.0046); the untried causes of a
situation fading while the agent is elsewhere, by exp(-steps / 2000) (MountainCar -0.0044 beside
the two changes below, restlessness at a quarter, but Taxi's seed 1 -0.061, under its floor, and
CartPole 0.93 to 0.91); a TD(lambda) correction of every pair by the returns its plans collected
(MountainCar seed 0 -0.0081 to -0.0093). Two changes outside the planner together made
MountainCar adequate and were not kept either: restlessness at a tenth once a reward above 0
came (`exploration.py`) with no "no action" cause in a discrete Gymnasium space (there it is a
copy of the default action's channel) gave MountainCar -0.0042 (0.70), Acrobot -0.0030 and
grid1d_noise +0.783, but FrozenLake +0.0057 (0.44: seeds 1 and 3 circle the safe row), Blackjack
-0.0446 (under DQN's -0.035) and MountainCarContinuous +0.0030 (0.28, its first flags came from
the holds). Restlessness at a quarter once rewarded, alone: MountainCar -0.0059.

Retries (`retry_scale`): in a situation visited N times where some cause has had several effects
(`Model.branches`), a cause stays valued by optimism until it has been tried retry_scale *
sqrt(N) times. With one try, one unlucky outcome condemns a move for good: on FrozenLake8x8
(seed 1) a slippery move that once slid into a hole was never taken again, and the agent
walked the one move it kept into the holes beside it. A situation seen seldom (0.1 * sqrt(N)
< 1: N < 100, half of Acrobot's twice or less) or where nothing has branched (a deterministic
world) still settles a cause with one try. The agent turns retries off for good once a sensor
is graded (`retries`): situations matched by angle then lump world states (a camera's views, a
raw position), several effects say little about chance there, and retries only cost
(visual_search +0.937 against +0.969 over seeds 0-4). Binary sensors keep them, the Gym
bridge's bins of a continuous observation included.

The figures here were measured at a71c46b, before the choice drew from a random stream of its
own (README, issue 23's section, has the seeds since); with it, FrozenLake8x8's seed 4 shows the
same failure: without retries it falls in 91 times a quarter (-0.0097), with them +0.0075.
Over seeds 0-4 and 5-9 (the mean of each five, 30,000 steps, in-process), retries against none:
FrozenLake8x8 +0.0042 and +0.0064 against -0.0004 and +0.0038 (normalised 0.47 and 0.73 against
-0.04 and 0.43), MountainCarContinuous +0.0053 and +0.0079 against +0.0027 and +0.0036 (0.46 and
0.69 against 0.24 and 0.31), CliffWalkingSlippery +0.0032 and +0.0031 against +0.0013 and +0.0014,
FrozenLake +0.0115 and +0.0118 against +0.009 and +0.0089, Acrobot -0.0027 and -0.0031 against
-0.0026 and -0.0047, MountainCar -0.0073 and -0.0078 against -0.0063 and -0.0090; they cost Pendulum
(-0.193 and -0.228 against -0.183 and -0.199), Blackjack (-0.035 and -0.039 against -0.032 and
-0.037) and Taxi (+0.0142 and +0.0138 against +0.0161 and +0.0155). Issue 23's six classic tasks
average 0.62 and 0.67 normalised with them, 0.49 and 0.54 without; five are adequate on seeds 5-9
with them, three without. Tried and dropped: a retry valued at the best settled cause of its
situation, so that it ties with it and no plan travels to it, capped at 3 tries (FrozenLake8x8
+0.0070 on seeds 0-4 but +0.0028 on 5-9, Pendulum -0.216, Acrobot -0.0035; a cap of 2: FrozenLake8x8
+0.0033); optimism capped at 3 tries (visual_search +0.965 before the graded sensors' rule,
MountainCar -0.0076, Pendulum -0.209); a fixed 3 tries wherever a cause branched (FrozenLake8x8
+0.0052); branching counted only where half of a situation's causes tried twice had several effects
(MountainCar -0.0082), or only where no effect was the situation itself (FrozenLake8x8 seed 1
-0.0033: its slides into walls stay put); no branching condition at all (0.1: Taxi +0.0036, illegal
pickups retried; 0.2: Acrobot -0.0062); 0.05 (FrozenLake8x8 +0.0013); a share of the visits (0.005
N: +0.0020).
"""

from __future__ import annotations

import math

import numpy as np

from .mathops import grow
from .model import Model
from .params import AgentParams

__all__ = ["Planner"]

INITIAL_SITUATIONS = 64
"""Situation rows allocated at first (they grow with the situation table)."""


class Planner:
    """Values of situations and causes, backed up from the model within a budget per step."""

    def __init__(self, n_causes: int, params: AgentParams) -> None:
        """Starts with no situations and no reward seen."""
        self.n_causes = n_causes
        self.discount = params.discount
        self.known_count = params.known_count
        self.retry_scale = params.retry_scale
        self.retries = params.retry_scale > 0.0
        """Whether several effects of a cause may mean chance; the agent turns this off for good
        once a sensor is graded (its situations then lump world states)."""
        self.bonus = params.novelty_bonus
        self.budget = params.planning_budget
        self.span = params.optimism_span
        self.best_reward = 0.0
        """Best reward seen so far, at least 0: what optimism promises an untried cause."""
        self.tried_since_best = 0
        """Causes tried for the first time (in their situation) since the best reward rose."""
        self.optimism = 0.0
        """What a cause not yet tried is worth (see `_update_optimism`)."""
        self._update_optimism()
        self.value = np.zeros(INITIAL_SITUATIONS)
        """V(s) of each situation."""
        self.q = np.zeros((INITIAL_SITUATIONS, n_causes))
        """Q(s, c) of each situation and cause, as of its last backup."""
        self.cursor = 0
        """Next entry of the rolling sweep (a model larger than the budget)."""
        self._swept = np.zeros(INITIAL_SITUATIONS * n_causes)
        """Per pair, the sum of weight * V(effect) over the entries swept so far."""
        self._swept_weight = np.zeros(INITIAL_SITUATIONS * n_causes)
        """Per pair, the weight of the entries swept so far."""
        self.backups = 0
        """Entries backed up at the last `plan` (for stats and the budget test)."""
        self._owed = 0
        """Situations of the whole sweep `plan` left for `sweep` (0: none owed)."""
        self._unknown = np.zeros((INITIAL_SITUATIONS, n_causes), dtype=bool)
        """`unknown` of every pair, as of the model's records `_sync` last read."""
        self._synced: tuple[int, bool] | None = None
        """The model's generation and `retries` that `_unknown` was derived under."""
        self.settled = np.zeros(n_causes, dtype=bool)
        """Per cause of the situation of the last `plan` (or `backup`), whether it is tried
        enough there to be valued by its estimate (deliberation lets only such a choice
        persist)."""

    def _update_optimism(self) -> None:
        """The value of a cause not yet known: the hoped-for reward, and the bonus, forever.

        The hope is the best reward seen, raised toward the largest possible reward (1) by a
        margin that fades as causes are tried for the first time without anything better
        turning up: exp(-tried / optimism_span).
        """
        fading = np.exp(-self.tried_since_best / self.span)
        hope = self.best_reward + (1.0 - self.best_reward) * fading
        self.optimism = (hope + self.bonus) / (1.0 - self.discount)

    def add_situation(self, s: int) -> None:
        """A new situation: every cause is untried, so it is worth `optimism`."""
        if s >= self.value.shape[0]:
            self.value = grow(self.value, s + 1)
            self.q = grow(self.q, s + 1)
            self._swept = grow(self._swept, (s + 1) * self.n_causes)
            self._swept_weight = grow(self._swept_weight, (s + 1) * self.n_causes)
            self._unknown = grow(self._unknown, s + 1)
        self.value[s] = self.optimism
        self.q[s] = self.optimism

    def observe(self, reward: float, new_pair: bool = False) -> None:
        """Learns the reward scale optimism promises.

        Args:
            reward: The reward just received.
            new_pair: Whether it came from a cause tried for the first time in its situation.
        """
        if reward > self.best_reward:
            self.best_reward = reward
            self.tried_since_best = 0
        elif new_pair:
            self.tried_since_best += 1
        else:
            return
        self._update_optimism()

    def unknown(
        self, count: np.ndarray, visits: np.ndarray | float, branched: np.ndarray | bool
    ) -> np.ndarray:
        """Which pairs of `count` (a row of causes per situation) optimism still values.

        `visits` and `branched` are each situation's `Model.departures` and `Model.branches`
        (arrays for rows of `count`, scalars for one row).

        A cause is known once tried `known_count` times, and, where retries are on, in a
        situation visited N times where some cause has had several effects (`branches`), not
        before retry_scale * sqrt(N) times: the more often the agent is somewhere that chance
        rules, the less one unlucky outcome may condemn a cause there for good.
        """
        if not self.retries:
            return count < self.known_count
        # one situation (`_sync`, every step) in plain floats: the array form on a one-row
        # slice cost 30,000 more instructions a grid1d step (555,533 against 525,161)
        if count.ndim == 1:
            need = math.sqrt(float(visits)) * self.retry_scale if branched else 0.0
            return np.less(count, max(need, float(self.known_count)))
        need = np.maximum(np.sqrt(visits) * self.retry_scale * branched, self.known_count)
        return count < need[:, None]

    def _sync(self, model: Model) -> None:
        """Brings `unknown`'s cached pairs up to date with the model's new records.

        Only the situations recorded since the last call change (`Model.touched`, one a step),
        so their rows are derived again; a renumbered or restored model, or retries turned
        off, derives every row.
        """
        key = (model.generation, self.retries)
        n = model.n_situations
        if key != self._synced:
            self._unknown = grow(self._unknown, n)
            self._unknown[:n] = self.unknown(
                model.count[:n], model.departures[:n], model.branches()
            )
            self._synced = key
        else:
            for s in model.touched:
                self._unknown[s] = self.unknown(
                    model.count[s], model.departures[s], model.branches(s)
                )
        model.touched.clear()

    def _q(
        self,
        model: Model,
        rows: slice | int,
        expected: np.ndarray,
        out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Q of the pairs of situation(s) `rows`, given sum(weight * V(effect)) per pair.

        Returns:
            Q (in `out` if given), and which pairs optimism values (`unknown`; shared, not to
            be written).
        """
        self._sync(model)
        n = model.tries[rows]
        expected = self.discount * expected
        expected /= n
        q = np.add(model.mean_reward[rows], expected, out=out)
        if self.bonus:
            q += self.bonus / np.sqrt(n)
        unknown = self._unknown[rows]
        np.putmask(q, unknown, self.optimism)
        return q, unknown

    def plan(
        self, model: Model, n_situations: int, current: int, sweep_first: bool = False
    ) -> np.ndarray:
        """Q of every cause in situation `current`, for the choice made now (not to be written).

        A model within `planning_budget` is swept whole, every situation backed up from the
        values the sweep before left (a Jacobi sweep), so the current situation's row needs
        only its own entries. Split (the default), this computes that row, and `sweep` does
        the rest after the action is chosen: the choice goes out a sweep sooner. With
        `sweep_first` the whole sweep comes now and the row is read from it: the same values
        for one pass instead of two, where nothing waits on the choice. A larger model is swept
        a budget at a time, and then the current situation backed up exactly from the newest
        values.
        """
        if model.size <= self.budget:
            if sweep_first:
                self.settled = ~self._sweep(model, n_situations)[current]
                return self.q[current]
            self._owed = n_situations
            q, unknown, _ = self._row(model, current)
            self.settled = ~unknown
            return q
        C = self.n_causes
        total = model.size
        start = min(self.cursor, total)
        stop = min(start + self.budget, total)
        pairs = n_situations * C
        self._swept[:pairs] += self._expected(model, start, stop, pairs)
        self._swept_weight[:pairs] += np.bincount(
            model.source[start:stop], weights=model.weight[start:stop], minlength=pairs
        )
        self.cursor = stop
        self.backups = stop - start
        if stop >= total:
            weight = self._swept_weight[:pairs].reshape(n_situations, C)
            count = model.count[:n_situations]
            # scaled to the pair's whole count: weight added since an entry was swept counts at
            # the mean value of the rest
            expected = self._swept[:pairs].reshape(n_situations, C) * np.divide(
                count, weight, out=np.zeros_like(count), where=weight > 0
            )
            rows = slice(0, n_situations)
            q, unknown = self._q(model, rows, expected)
            # a pair whose entries all came after the cursor passed keeps its last backup
            missed = (weight == 0.0) & ~unknown
            q[missed] = self.q[:n_situations][missed]
            self.q[:n_situations] = q
            self.value[:n_situations] = q.max(axis=1)
            self.reset_sweep()
        return self.backup(model, current)

    def sweep(self, model: Model) -> None:
        """The whole sweep a small model's `plan` left for after the choice (else nothing)."""
        n_situations, self._owed = self._owed, 0
        if n_situations:
            self._sweep(model, n_situations)

    def _sweep(self, model: Model, n_situations: int) -> np.ndarray:
        """Backs every situation up from the values before; returns which pairs optimism values."""
        total = model.size
        expected = self._expected(model, 0, total, n_situations * self.n_causes)
        rows = slice(0, n_situations)
        expected = expected.reshape(n_situations, -1)
        q, unknown = self._q(model, rows, expected, self.q[rows])
        np.maximum.reduce(q, axis=1, out=self.value[rows])
        self.cursor = 0
        self.backups = total
        return unknown

    def _expected(self, model: Model, start: int, stop: int, pairs: int) -> np.ndarray:
        """Per pair, the sum of weight * V(effect) over entries `start:stop`."""
        return np.bincount(
            model.source[start:stop],
            weights=model.weight[start:stop] * self.value[model.effect[start:stop]],
            minlength=pairs,
        )

    def _row(self, model: Model, s: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Q of situation `s` from its own entries, which pairs optimism values, and how many."""
        entries, causes, effects = model.row(s)
        expected = np.bincount(
            causes, weights=model.weight[entries] * self.value[effects], minlength=self.n_causes
        )
        q, unknown = self._q(model, s, expected)
        return q, unknown, entries.size

    def backup(self, model: Model, s: int) -> np.ndarray:
        """Backs up situation `s` exactly from its own entries; returns its Q."""
        q, unknown, n_entries = self._row(model, s)
        self.q[s] = q
        self.value[s] = q[q.argmax()]
        self.settled = ~unknown
        self.backups += n_entries
        return q

    def reset_sweep(self) -> None:
        """Starts the rolling sweep afresh (after the model renumbered its entries)."""
        self.cursor = 0
        self._swept[:] = 0.0
        self._swept_weight[:] = 0.0

    def keep_situations(self, kept: np.ndarray) -> None:
        """Renumbers the situations as `Situations.keep` did."""
        k = kept.size
        self.value[:k] = self.value[kept]
        self.q[:k] = self.q[kept]
        self.reset_sweep()

    def state(self, n_situations: int) -> dict[str, object]:
        """Arrays and counters that restore this planner exactly."""
        pairs = n_situations * self.n_causes
        return {
            "best_reward": self.best_reward,
            "tried_since_best": self.tried_since_best,
            "value": self.value[:n_situations],
            "q": self.q[:n_situations],
            "cursor": self.cursor,
            "backups": self.backups,
            "swept": self._swept[:pairs],
            "swept_weight": self._swept_weight[:pairs],
        }

    def load_state(self, state: dict[str, object], n_situations: int) -> None:
        """Restores what `state()` returned."""
        C = self.n_causes
        rows = max(INITIAL_SITUATIONS, n_situations)
        self.best_reward = float(state["best_reward"])  # type: ignore[arg-type]
        self.tried_since_best = int(state["tried_since_best"])  # type: ignore[call-overload]
        self._update_optimism()
        self.value = np.zeros(rows)
        self.value[:n_situations] = np.asarray(state["value"], dtype=np.float64)
        self.q = np.zeros((rows, C))
        self.q[:n_situations] = np.asarray(state["q"], dtype=np.float64).reshape(n_situations, C)
        self.cursor = int(state["cursor"])  # type: ignore[call-overload]
        self.backups = int(state["backups"])  # type: ignore[call-overload]
        self._swept = np.zeros(rows * C)
        self._swept[: n_situations * C] = np.asarray(state["swept"], dtype=np.float64)
        self._swept_weight = np.zeros(rows * C)
        self._swept_weight[: n_situations * C] = np.asarray(state["swept_weight"], dtype=np.float64)
        self._unknown = np.zeros((rows, C), dtype=bool)
        self._synced = None

"""Reactive action selection: the value of each cause, read straight off the sensed features.

The paper: "the entire feature activity vector is used to seed predictions from the model and
actions are executed with a magnitude proportional to the quality of match". Here the sensed
features (the sensors, with graded ones binned by the discretiser) each carry a value per cause,
and the value of a cause in the present is the sum over the active features,

    Q(phi, c) = w_0c + sum_f phi_f w_fc,

learned by Watkins's Q(lambda): off-policy, so it learns the greedy values from every step
whoever acts, with replacing traces cut where the step left the greedy path, and steps
normalised by |phi|^2. (Sarsa(lambda) learned less inside the arbiter's contest: Acrobot seed 0
-0.0067 against -0.0027.)

The trace is short, lambda 0.4 (`reaction_trace`). Over 30,000 steps, seeds 0-4, with seeds 5-9
in brackets, lambda 0.9 against 0.4 gave:
- Acrobot -0.0039 and -0.0026 (-0.0058 and -0.0047);
- Blackjack -0.0469 and -0.0316 (-0.0490 and -0.0370);
- Pendulum -0.1976 and -0.1827 (-0.1929 and -0.1987).
Lambda 0.5 did as well on Acrobot and Blackjack (-0.0025 and -0.0298) but gave Pendulum -0.217;
0.6 gave Acrobot -0.0053, Blackjack -0.0325 and Pendulum -0.212. On the tasks lambda was not
chosen on it gave, seeds 0-4 (5-9): grid1d_noise +0.809 against +0.795 (+0.801 against +0.788),
CartPole -0.0043 against -0.0043 (-0.0053 against -0.0047), Taxi +0.0161 against +0.0157
(+0.0155 and +0.0155); visual_search and MountainCarContinuous scored the same. A reading, not
measured: where reaction is needed the states do not repeat and each feature's value averages
many of them, so a long trace hands every one of them the luck of a whole episode.

The step is 0.03 (`reaction_rate`), chosen on Acrobot's seeds 0-4, where whether a seed learns
to swing is a draw that the step weighs on: over 30,000 steps, 0.02 learned on none of those
seeds (-0.0081), 0.03 on all five (-0.0016), 0.05 on three (-0.0046), 0.1 on two (-0.0050). On
seeds 5-9, not used to choose it, 0.03 gave -0.0058 against 0.02's -0.0035 (two seeds learned
against three), so over the ten seeds seven learn against three (mean -0.0037 against -0.0058).
On the other tasks where reaction learns, 0.03 against 0.02, seeds 0-4 (5-9): Pendulum -0.211
against -0.220 (-0.172 against -0.184), Blackjack -0.0300 against -0.0271 (-0.0350 against
-0.0341), Taxi +0.0146 against +0.0133, visual_search +0.977 against +0.962, CartPole -0.0044
against -0.0045, MountainCarContinuous +0.0048 either way, grid1d_noise +0.778 against +0.809
(+0.771 on seeds 5-9). 0.05 took grid1d_noise to +0.437, where noise channels' values follow
their luck, and Pendulum to -0.235: a larger step is dropped for them.

A state never met
before is valued by what its features earned elsewhere: this is where experience carries over
between similar states, which the situations (`situations.py`), one table row per sensed state,
cannot do. Acrobot is the case in point: its tip rises when the torque follows one joint's turn,
a rule over one velocity feature, while its 6 readings make a new situation on most steps.

The created features (`feature_creator.py`) are not among the values' features: measured, they
gave nothing. Over 30,000 steps, seeds 0-4, their activity beside the sensed code, at its step,
gave Acrobot -0.0054, Blackjack -0.0497 and Pendulum -0.233 (without: -0.0016, -0.0300, -0.211),
grid1d_noise +0.793 (+0.778), and CartPole, Taxi and MountainCarContinuous within 0.0006 of
their scores without. Most groups hold the previous action or features, so their features tell
apart histories rather than states. Only the features of groups of sensors, at a fifth of the
step, gave Blackjack -0.0305, Acrobot -0.0023, Pendulum -0.211, grid1d_noise +0.778, CartPole
-0.0041, Taxi +0.0151, MountainCarContinuous +0.0048 and visual_search +0.976: the scores
without, within the seeds' spread. Nor could a task be built where they decide: grouping follows
co-activity alone, so two sensors that matter only together (an exclusive or, beside 12 noise
channels) were never grouped apart from the noise (12,000 steps: one group of all 18 inputs; with
`min_coactivity` 0.3, random pairs).

Reaction chooses the cause of highest value (ties at random), at full strength; whether it or
deliberation acts is the arbiter's call (`arbiter.py`). Until the arbiter first gives reaction
a turn, its values would be learned for nothing on most tasks (every task whose situations
repeat), so it only remembers the latest steps (raw sensors to 1/255, reward, cause) and learns
from them in order when the contest opens: where it opens by step 30,000 that is every step so
far, coded with the bins known by then. Measured over seeds 0-4 (30,000 steps): the same score
as learning every step on Acrobot, Blackjack, grid1d_noise, CartPole, Pendulum,
MountainCarContinuous and visual_search, Taxi +0.0157 against +0.0152; a memory of the last
5,000 steps lost on Pendulum, whose contests open at blocks 6 and 7 (seeds 0-1: -0.216 and
-0.324 against -0.164 and -0.244). grid1d in-process, CPU time, best of 3 runs of 10,000 steps,
4 rounds interleaved with the code that learned every step: 5,669-7,180 steps/s against
4,744-6,049.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .mathops import widen
from .params import AgentParams

__all__ = ["Reaction"]

REPLAY_STEPS = 30_000
"""Most steps remembered for learning when reaction is first needed: a contest opens at block 5
at the earliest, and where it opens later every step before it counts (Pendulum's open at
blocks 6 and 7 on seeds 0-1, and a memory of 5,000 steps lost there)."""
REPLAY_BYTES = 2 << 20
"""Most bytes the remembered sensors take, one byte per sensor (fewer steps for wide inputs:
visual_search's 60 sensors keep 30,000, a 1,000-channel camera 2,097)."""
LEVELS = 255
"""A remembered sensor is kept to 1/255: far finer than a bin (1/16)."""


class Reaction:
    """A linear value of every cause over the sensed features, and its choice."""

    def __init__(self, n_sensed: int, n_causes: int, params: AgentParams) -> None:
        """Starts with every value at 0, for a sensed code of `n_sensed` entries.

        The code starts as the raw sensors, so `n_sensed` of them are remembered per step until
        `replay`.
        """
        self.n_causes = n_causes
        self.rate = params.reaction_rate
        self.decay = params.discount * params.reaction_trace
        """Per step, the fading of the eligibility of past features (gamma * lambda)."""
        self.discount = params.discount
        size = n_sensed + 1
        self.weights = np.zeros((size, n_causes))
        """Row 0: the constant feature; row 1 + i: sensed feature i."""
        self.trace = np.zeros((size, n_causes))
        self._phi = np.zeros(size)
        self._phi[0] = 1.0
        self._prev = np.zeros(size)
        self._prev_cause = -1
        self.capacity = max(1, min(REPLAY_STEPS, REPLAY_BYTES // n_sensed))
        """Steps the memory holds, the latest (0 once replayed: it is not needed again)."""
        self.remembered = 0
        """Steps remembered so far."""
        self._sensors = np.zeros((self.capacity, n_sensed), dtype=np.uint8)
        self._rewards = np.zeros(self.capacity, dtype=np.float32)
        self._causes = np.zeros(self.capacity, dtype=np.int32)

    def remember(self, sensors: np.ndarray, reward: float, cause: int) -> None:
        """Keeps one step for `replay`: what `learn` would have been given for it."""
        i = self.remembered % self.capacity
        self._sensors[i] = sensors * LEVELS + 0.5  # rounded as it is cast to a byte
        self._rewards[i] = reward
        self._causes[i] = cause
        self.remembered += 1

    def replay(self, code: Callable[[np.ndarray], np.ndarray]) -> int:
        """Learns from the remembered steps, oldest first, then forgets them.

        Args:
            code: The sensed code of raw sensors (the discretiser's, as it is now).

        Returns:
            How many steps it learned from.
        """
        held = self._held()
        for i in held:
            q = self.predict(code(self._sensors[i] / LEVELS))
            self.learn(float(self._rewards[i]), q, int(self._causes[i]))
        self._forget()
        return int(held.size)

    def _memory(self) -> dict[str, np.ndarray]:
        """The remembered steps' arrays, by their checkpoint names."""
        return {"sensors": self._sensors, "rewards": self._rewards, "causes": self._causes}

    def _held(self) -> np.ndarray:
        """Rows of the remembered steps still held, oldest first."""
        count = min(self.remembered, self.capacity)
        return np.arange(self.remembered - count, self.remembered) % max(self.capacity, 1)

    def _forget(self) -> None:
        """Frees the memory: once reaction learns every step it is not needed again."""
        self.capacity = 0
        self.remembered = 0
        self._sensors = self._sensors[:0].copy()
        self._rewards = self._rewards[:0].copy()
        self._causes = self._causes[:0].copy()

    def widen(self, n_sensed: int) -> None:
        """The sensed code grew to `n_sensed` entries; the new features start at 0."""
        size = n_sensed + 1
        for name in ("weights", "trace", "_phi", "_prev"):
            setattr(self, name, widen(getattr(self, name), size))

    def predict(self, sensed: np.ndarray) -> np.ndarray:
        """The value of every cause for the sensed code (kept for `learn`)."""
        phi = self._phi
        phi[1 : 1 + sensed.size] = sensed
        phi[1 + sensed.size :] = 0.0
        return phi @ self.weights

    def choose(self, q: np.ndarray, rng: np.random.Generator) -> int:
        """The cause of highest value in `q`, ties drawn at random."""
        best = np.flatnonzero(q >= q.max())
        return int(best[rng.integers(best.size)]) if best.size > 1 else int(best[0])

    def learn(self, reward: float, q: np.ndarray, cause: int) -> None:
        """The Q(lambda) step of the transition that ended now; then traces the new pair.

        Args:
            reward: The reward that came with the present state.
            q: `predict`'s values for the present state.
            cause: The cause taken now (outside 0..n_causes-1: none to learn from).
        """
        learnable = 0 <= cause < self.n_causes
        if self._prev_cause >= 0:
            target = reward + self.discount * float(q.max())
            delta = target - float(self._prev @ self.weights[:, self._prev_cause])
            self.weights += (self.rate * delta) * self.trace
        if not learnable or q[cause] < q.max():  # off the greedy path: earlier credit stops here
            self.trace[:] = 0.0
        else:
            self.trace *= self.decay
        if not learnable:
            self._prev_cause = -1
            return
        phi = self._phi
        active = phi > 0.0
        self.trace[active] = 0.0
        self.trace[active, cause] = phi[active] / float(phi @ phi)
        self._prev[:] = phi
        self._prev_cause = cause

    def state(self) -> dict[str, object]:
        """Arrays that restore this learner exactly."""
        return {
            "weights": self.weights,
            "trace": self.trace,
            "prev": self._prev,
            "prev_cause": self._prev_cause,
            "capacity": self.capacity,
            "remembered": min(self.remembered, self.capacity),
            # oldest first, only what is held: a young agent's checkpoint stays small
            **{name: array[self._held()] for name, array in self._memory().items()},
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.weights = np.array(state["weights"], dtype=np.float64)
        self.trace = np.array(state["trace"], dtype=np.float64)
        self._prev = np.array(state["prev"], dtype=np.float64)
        self._prev_cause = int(state["prev_cause"])  # type: ignore[call-overload]
        if "remembered" in state:  # absent before replay: nothing remembered
            if int(state["capacity"]) == 0:  # type: ignore[call-overload]
                self._forget()
            # the held steps go back oldest first from row 0, the latest that fit
            stored = {name: np.asarray(state[name]) for name in self._memory()}
            self.remembered = min(stored["causes"].shape[0], self.capacity)
            for name, array in self._memory().items():
                array[: self.remembered] = stored[name][stored[name].shape[0] - self.remembered :]
        else:
            self.remembered = 0
        self._phi = np.zeros(self.weights.shape[0])
        self._phi[0] = 1.0

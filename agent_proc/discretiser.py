"""The discretiser: graded sensors whose magnitude the situations would blur become bins.

Situations are matched by angle (`situations.py`), and angle ignores magnitude: one number in
[0, 1] is always one situation, and (0.1, 0.1) is the same situation as (0.9, 0.9). A camera's
channels are different: a view is a pattern over many channels, and its direction is what
tells one view from another. So the agent tells the two apart by what the situations do to each
channel: every graded channel (one that has taken a value strictly between 0 and 1) is compared,
step by step, with the same channel of the situation's prototype, and a channel whose mean
squared difference passes `scalar_spread` squared, over at least `SPREAD_SAMPLES` steps, is
turned into `scalar_bins` bins of equal width: from then on the sensed state carries a one-hot
over its bins in place of its raw value, and the situations tile its range.

Measured (5,000 steps, seed 0, root mean square difference from the prototype per graded
channel): image1d 0.000, handeye 0.003-0.005, visual_search 0.004-0.011 (views within a
situation are within its angle), against grid1d_cont 0.29 and grid2d_cont 0.21 (raw positions).
Over 30,000 steps a few camera channels do pass (handeye 3 of its 50 center-surround channels,
visual_search 4), and both score as without them (seed 0: +0.8785 and +0.9817; the issue-14
table has +0.878 and +0.984 over seeds 0-4). Without the discretiser grid1d_cont scores -0.013
and grid2d_cont +0.127; with 16 bins +0.82 and +0.82 (seeds 0-1; 12 bins +0.68 and +0.83, 24
bins +0.88 and +0.81).

The sensed code keeps one layout for the agent's life: the sensors first (a binned channel reads
0 there), then the bins of each binned channel in the order they were binned. The code only
grows, so what the situations and feature values have learned keeps its indices.
"""

from __future__ import annotations

import numpy as np

from .params import AgentParams

__all__ = ["Discretiser"]

SPREAD_SAMPLES = 1000
"""Steps over which a graded channel's spread is measured before it may be binned."""


class Discretiser:
    """Which graded sensors are binned, and the sensed code with their bins."""

    def __init__(self, n_sensors: int, params: AgentParams) -> None:
        """Starts with no channel seen graded and none binned."""
        self.n_sensors = n_sensors
        self.n_bins = params.scalar_bins
        self.limit = params.scalar_spread**2
        self.graded = np.zeros(n_sensors, dtype=bool)
        """Channels that have taken a value strictly between 0 and 1."""
        self.any_graded = False
        """Whether some channel is graded: `graded.any()`, kept as a flag for the step's check."""
        self.binned = np.zeros(n_sensors, dtype=bool)
        self.order = np.zeros(0, dtype=np.int64)
        """The binned channels, in the order their bins follow the sensors in the code."""
        self.size = n_sensors
        """Length of the sensed code."""
        self._squares = np.zeros(n_sensors)
        self._samples = 0
        self._candidates = np.zeros(n_sensors, dtype=bool)
        """Graded channels not binned yet, whose spread is measured."""
        self._measuring = False
        """Whether some channel's spread is being measured: `_candidates.any()`, kept as a flag."""

    def code(self, sensors: np.ndarray) -> np.ndarray:
        """The sensed state: the sensors, with each binned channel's value moved to its bins."""
        if self.order.size == 0:
            return sensors
        out = np.zeros(self.size)
        out[: self.n_sensors] = sensors
        out[self.order] = 0.0
        values = sensors[self.order]
        index = np.minimum((values * self.n_bins).astype(np.int64), self.n_bins - 1)
        index += self.n_sensors + self.n_bins * np.arange(self.order.size)
        out[index] = 1.0
        return out

    def observe(self, sensors: np.ndarray, prototype: np.ndarray, recalled: bool = False) -> bool:
        """Compares the graded channels with the situation's prototype; bins those that spread.

        Args:
            sensors: The raw sensors of this step.
            prototype: The sensed code of the situation they were matched to.
            recalled: Whether their code was met before (`Situations.recalled`). No channel
                can then turn graded: the code's unbinned channels are the raw values met
                then, and its binned ones are graded already.

        Returns:
            Whether channels were binned (the code is longer from the next step on).
        """
        # sum s(1 - s) > 0 exactly when some value lies strictly between 0 and 1: one product
        # where binary sensors, the common case, need no mask
        if not recalled and np.dot(sensors, 1.0 - sensors) > 0.0:
            new = (sensors > 0.0) & (sensors < 1.0) & ~self.graded
            if new.any():
                self.graded |= new
                self.any_graded = True
                self._update_candidates()
        if self.n_bins == 0 or not self._measuring:
            return False
        candidates = self._candidates
        difference = sensors[candidates] - prototype[: self.n_sensors][candidates]
        self._squares[candidates] += difference * difference
        self._samples += 1
        if self._samples < SPREAD_SAMPLES:
            return False
        spread = candidates & (self._squares > self.limit * self._samples)
        self._squares[:] = 0.0
        self._samples = 0
        if not spread.any():
            return False
        channels = np.flatnonzero(spread)
        self.binned[channels] = True
        self.order = np.concatenate([self.order, channels])
        self.size = self.n_sensors + self.n_bins * self.order.size
        self._update_candidates()
        return True

    def _update_candidates(self) -> None:
        """The graded channels not binned yet: those whose spread is still measured."""
        self._candidates = self.graded & ~self.binned
        self._measuring = bool(self._candidates.any())

    def state(self) -> dict[str, object]:
        """What restores this discretiser exactly."""
        return {
            "graded": self.graded,
            "order": self.order,
            "squares": self._squares,
            "samples": self._samples,
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.graded = np.asarray(state["graded"], dtype=bool).copy()
        self.order = np.asarray(state["order"], dtype=np.int64).copy()
        self.binned = np.zeros(self.n_sensors, dtype=bool)
        self.binned[self.order] = True
        self.size = self.n_sensors + self.n_bins * self.order.size
        self._squares = np.asarray(state["squares"], dtype=np.float64).copy()
        self._samples = int(state["samples"])  # type: ignore[call-overload]
        self.any_graded = bool(self.graded.any())
        self._update_candidates()

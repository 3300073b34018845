"""cue: a cue, then a `go` step that looks the same after either cue (what the sensors alias).

Rules: trials of three steps. At the cue step one of two cues (A or B, drawn at random) shows;
at the `go` step only `go` shows, the same after either cue; the action taken there is judged
at the result step: +1 for the action that matches the trial's cue (`left` after A, `right`
after B), -1 for the other one, -0.5 for none (or both). A policy that reads only the present
sensors is right half of the time at best; one that remembers the cue is always right. It is
the task of `tests/agent/test_distinctions.py` (issue 23, "features in the choice"): a
situation is the sensed state, so `go` is one situation, and only a created feature, which
holds the cue step's features, tells its two states apart (`agent_proc/distinctions.py`).

| sensor  | meaning                                     | range  |
|---------|---------------------------------------------|--------|
| cue_a   | 1 at a cue step showing A                   | {0, 1} |
| cue_b   | 1 at a cue step showing B                   | {0, 1} |
| go      | 1 at the `go` step                          | {0, 1} |
| result  | 1 at the result step                        | {0, 1} |

| action | meaning                        |
|--------|--------------------------------|
| left   | the answer to cue A            |
| right  | the answer to cue B            |

| reward                                                                   | range       |
|--------------------------------------------------------------------------|-------------|
| at the result step: +1 right, -1 wrong, -0.5 no answer; 0 at other steps | [-1, 1]     |

Observation: `phase` (0 cue, 1 go, 2 result), `cue` (the trial's cue, 0 A or 1 B: the world's,
shown to the agent only at the cue step) and `outcome` (the result step's reward, else 0).
Episodes never end. Oracle: at `go`, the action of the trial's cue (+1/3 a step). The best
trivial policy, one action held, is right half of the time (0 a step). Events (`becca bench
suite`): `hits` and `misses` (result steps after a right and a wrong answer).

Measured (`uv run becca bench suite --in-process --tasks cue --seeds 5`, 30,000 steps, the last
quarter): BECCA +0.182 a step, normalised 0.54 (seeds 0-4: +0.220, +0.333, +0.016, +0.268,
+0.075), and -0.001 with `max_distinctions=0`; qlearn +0.004, random +0.001, the floor +0.003
(`right` held), the oracle +0.333.

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, Oracle, Preprocess, RewardCalc, State, Task, TaskSpec, World

__all__ = ["CueWorld", "CuePreprocess", "CueReward", "make_task"]

CUE, GO, RESULT = 0, 1, 2
"""The phases of a trial."""
RIGHT, WRONG, NO_ANSWER = 1.0, -1.0, -0.5
"""The result step's reward for each answer."""
NO_CHOICE = -1
"""The command's `choice` when no single answer was given."""


class CueWorld(World):
    """The trials: draws each trial's cue, and judges the answer given at its `go` step."""

    family = "cue"
    obs_spec = {
        "phase": ArraySpec("phase", (1,), "int64"),
        "cue": ArraySpec("cue", (1,), "int64"),
        "outcome": ArraySpec("outcome", (1,), "float64"),
    }
    command_spec = {"choice": ArraySpec("choice", (1,), "int64")}

    def __init__(self) -> None:
        self._rng = np.random.default_rng()
        self._phase, self._cue = CUE, 0

    def reset(self, *, seed: int | None = None) -> Arrays:
        """The first trial's cue step, its cue drawn from the seed."""
        self._rng = np.random.default_rng(seed)
        self._phase, self._cue = CUE, int(self._rng.integers(2))
        return self._obs(0.0)

    def step(self, command: Arrays) -> Arrays:
        """The next step of the trial, or a new trial's cue step after a result step."""
        outcome = 0.0
        if self._phase == GO:
            choice = int(command["choice"][0])
            outcome = NO_ANSWER if choice == NO_CHOICE else RIGHT if choice == self._cue else WRONG
        self._phase = (self._phase + 1) % 3
        if self._phase == CUE:
            self._cue = int(self._rng.integers(2))
        return self._obs(outcome)

    def _obs(self, outcome: float) -> Arrays:
        return {
            "phase": np.array([self._phase], dtype=np.int64),
            "cue": np.array([self._cue], dtype=np.int64),
            "outcome": np.array([outcome]),
        }

    def state(self) -> State:
        """The phase, the trial's cue and the generator's state."""
        return {"phase": self._phase, "cue": self._cue, "rng": self._rng.bit_generator.state}

    def load_state(self, state: State) -> None:
        """Puts the trial and the generator where the snapshot has them."""
        self._phase, self._cue = int(state["phase"]), int(state["cue"])
        self._rng.bit_generator.state = state["rng"]


class CuePreprocess(Preprocess):
    """The phase's sensor (the cue's at a cue step); one answer channel per cue."""

    sensor_names = ("cue_a", "cue_b", "go", "result")
    action_names = ("left", "right")

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot: cue A or cue B at a cue step, else `go` or `result`."""
        phase = int(obs["phase"][0])
        out = np.zeros(4)
        out[int(obs["cue"][0]) if phase == CUE else phase + 1] = 1.0
        return out

    def command(self, action: np.ndarray) -> Arrays:
        """The one active channel's answer; none, or both, is no answer."""
        active = np.flatnonzero(np.asarray(action) > 0.5)
        choice = int(active[0]) if active.size == 1 else NO_CHOICE
        return {"choice": np.array([choice], dtype=np.int64)}


class CueReward(RewardCalc):
    """The result step's judgement of the answer, 0 at every other step."""

    event_names = ("hits", "misses")

    def reward(self, obs: Arrays) -> float:
        """The outcome the observation carries."""
        return float(obs["outcome"][0])

    def events(self, obs: Arrays) -> tuple[bool, ...]:
        """A right answer, a wrong one."""
        outcome = float(obs["outcome"][0])
        return (outcome == RIGHT, outcome == WRONG)


def _oracle(task: Task) -> Oracle:
    def answer(obs: Arrays) -> np.ndarray:
        action = np.zeros(2)
        if int(obs["phase"][0]) == GO:
            action[int(obs["cue"][0])] = 1.0
        return action

    return answer


make_task = TaskSpec("cue", CueWorld, CuePreprocess, CueReward, _oracle)
"""The cue task and its oracle, which knows the trial's cue."""

"""The BECCA agent: the feature creator and the reinforcement learner composed, one step at a time.

One step (the paper's figure 1), in three parts. `perceive`, on the sensors: code the sensed
state, binning every graded sensor that the situations would blur (`discretiser.py`), and find
the situation it is in (`situations.py`), with the created features chosen as distinctions where
the sensors alias states (`distinctions.py`). `decide`, on the reward: train the model on the
transition that just ended (`model.py`), and set its reward against the created features of
its step (`distinctions.py`); plan over the model within a bounded budget
(`planner.py`); value every cause from the sensed features (`reaction.py`, which before the
arbiter's first contest only remembers the step); let the arbiter say who acts (`arbiter.py`):
deliberation, the cause of highest planned value (or explore, `exploration.py`: a random action
held for a while when the running reward sits near the worst seen), or reaction, the cause of
highest feature value. `reflect`, once the action is chosen: update groups and features and
express the input as feature activity (`feature_creator.py`); attend to the most salient
feature and update working memory (`attention.py`, `working_memory.py`); finish the planner's
sweep (a whole `step`, where nothing waits for the action, sweeps before choosing instead: the
same values in one pass); set deliberation's goals; feed the executed action back to working
memory; let reaction learn. The cause the model and the feature values learn from is the action
executed at full strength, or no action.

Where the 2012 design departs: the model's context is the situation rather than working memory,
a planner links its transitions instead of a one-step choice with a 10-step reward trace, equally
good choices persist for a while, a dissatisfied agent holds random actions, and deliberation
and reaction take turns (reaction's only where new situations keep coming) rather than adding
their actions; each module's docstring gives the measurements behind it.

Example:
    >>> import numpy as np
    >>> from agent_proc import Agent
    >>> agent = Agent(n_sensors=3, n_actions=2, seed=0)
    >>> actions = agent.step(np.array([1.0, 0.0, 0.5]), reward=0.0)
    >>> actions.shape, bool(((actions >= 0) & (actions <= 1)).all())
    ((2,), True)
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import checkpoint as ckpt
from .arbiter import Arbiter, Controller
from .attention import Attention
from .checkpoint import CheckpointError, Interface, InterfaceMismatch
from .deliberation import Deliberation
from .discretiser import Discretiser
from .distinctions import DistinctionFinder
from .exploration import Exploration, Mode
from .feature_creator import FeatureCreator
from .model import Model
from .params import AgentParams
from .planner import Planner
from .reaction import Reaction
from .situations import Situations
from .working_memory import WorkingMemory

__all__ = ["Agent"]

LOG = logging.getLogger(__name__)
"""One line when reaction first gets a turn: its replay is a pause inside that step."""

NO_SITUATION = -1
"""Marks that no transition is pending (before the first step)."""


class Agent:
    """A BECCA agent for `n_sensors` inputs in [0, 1] and `n_actions` outputs in [0, 1]."""

    def __init__(
        self,
        n_sensors: int,
        n_actions: int,
        seed: int | None = 0,
        sensor_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
        family: str | None = None,
        idle_action: bool = True,
        **params: Any,
    ) -> None:
        """Builds a fresh agent.

        Args:
            n_sensors: Number of sensor channels (at least 1).
            n_actions: Number of action channels (at least 1).
            seed: Seed of the agent's only random generator.
            sensor_names: Optional names of the sensor channels (recorded in checkpoints).
            action_names: Optional names of the action channels.
            family: Optional world family the agent is trained on.
            idle_action: Whether the world leaves itself alone when no channel is on (the
                interface's `idle_action`); when it does not, `idle_cause` defaults to off.
            **params: Overrides of `AgentParams` fields.

        Raises:
            ValueError: For bad counts, names of the wrong length or unknown parameters.
        """
        for name, value in (("n_sensors", n_sensors), ("n_actions", n_actions)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"Agent: {name} must be an integer >= 1, got {value!r}")
        names: dict[str, tuple[str, ...] | None] = {}
        for label, given, count in (
            ("sensor_names", sensor_names, n_sensors),
            ("action_names", action_names, n_actions),
        ):
            if given is not None:
                given = tuple(str(x) for x in given)
                if len(given) != count:
                    raise ValueError(f"Agent: {label} has {len(given)} names for {count} channels")
            names[label] = given
        self.interface = Interface(
            int(n_sensors), int(n_actions), names["sensor_names"], names["action_names"], family
        )
        if not idle_action:
            params.setdefault("idle_cause", False)
        self.params = AgentParams.from_dict(params)
        self.rng = np.random.default_rng(seed)
        """The choice's draws: exploration, deliberation's and reaction's ties."""
        self.attention_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        """Attention's noise, a stream of its own (see `reflect`)."""
        self._build()

    def _build(self) -> None:
        """Allocates every part and buffer for the current interface and parameters."""
        ns, na = self.interface.n_sensors, self.interface.n_actions
        p = self.params
        self.n_sensors, self.n_actions = ns, na
        self.n_base = ns + na
        self.no_action = na
        """The cause index of not acting (causes 0..na-1 are the action channels); with
        `idle_cause` off it is never chosen, and a step without any action is not learned from."""
        n_causes = na + 1 if p.idle_cause else na
        self.action_slice = slice(ns, ns + na)
        self.features = FeatureCreator(self.n_base, p)
        cap = self.features.capacity
        self.attention = Attention(self.action_slice, cap, p)
        self.memory = WorkingMemory(cap, p)
        self.situations = Situations(ns, p)
        self.distinctions = DistinctionFinder(n_causes, self.n_base, cap, p)
        self.model = Model(n_causes, p)
        self.planner = Planner(n_causes, p)
        self.discretiser = Discretiser(ns, p)

        self.deliberation = Deliberation(na, ns, cap, p.tie_tolerance, p.tie_persistence)
        self.reaction = Reaction(ns, n_causes, p)
        self.arbiter = Arbiter(p)
        self.exploration = Exploration(na, p)
        self.step_count = 0
        self._inputs = np.zeros(cap)
        """[sensors, previous action, previous created-feature activity]."""
        self._activity = np.zeros(cap)
        """[sensors, previous action, current created-feature activity]: the feature activity."""
        self._situation = NO_SITUATION
        """The situation the pending transition started in."""
        self._distinction_values = np.zeros(p.max_distinctions)
        """This step's distinction channels: the chosen distinctions' inputs (`distinctions.py`)."""
        self._features_then = np.zeros(cap - self.n_base)
        """The created features' activity when the pending transition's situation was matched
        (its inputs' previous features), for the distinction finder."""
        self._new_situation = False
        """Whether the latest sensed state made a new situation (for the arbiter)."""
        self._cause = self.no_action
        """The cause of the pending transition."""
        self._value = 0.0
        self._action = np.zeros(na)
        self._attended = -1
        self._mode = Mode.OBSERVE
        self._perceived: tuple[np.ndarray, np.ndarray, int] | None = None
        """This step's checked sensors, their code and situation, from `perceive`."""
        self._decided: tuple[float, int, Mode, np.ndarray | None, bool] | None = None
        """This step's reward, cause, mode, reaction's values and whether deliberation chose,
        from `decide`."""

    # --- the step -----------------------------------------------------------------------------

    def step(self, sensors: np.ndarray | Sequence[float], reward: float) -> np.ndarray:
        """Advances one time step: `perceive`, `decide` and `reflect`, in that order.

        Its planner sweeps before the choice (`decide`'s `sweep_first`): in one call nothing is
        gained by sending the action a sweep sooner, and one pass costs less than a row and a
        sweep. The values, the choice and the state are the same either way.

        Args:
            sensors: `n_sensors` floats in [0, 1].
            reward: The reward for the current situation, in [-1, 1].

        Returns:
            A new array of `n_actions` floats in [0, 1].

        Raises:
            ValueError: For a wrong length, NaN/inf or out-of-range values; the agent's state
                is then unchanged.
        """
        r = self._check_reward(reward)
        self.perceive(sensors)
        action = self._decide(r, sweep_first=True)
        self.reflect()
        return action

    def perceive(self, sensors: np.ndarray | Sequence[float]) -> None:
        """The first part of a step, on the sensors alone: the sensed code and the situation.

        None of it needs the step's reward, so the agent process runs it as soon as the
        sensors come, while the reward may still be on its way. Call `decide` next.

        Raises:
            ValueError: For bad sensors; the agent's state is then unchanged.
        """
        s = self._check_sensors(sensors)
        ns, nb = self.n_sensors, self.n_base
        x, f = self._inputs, self._activity
        if not self.distinctions.full:  # what the finder sets the pending pair's reward against
            self._features_then[:] = x[nb:]
        x[:ns] = s
        x[ns:nb] = self._action
        n = self.features.n_inputs
        x[nb:n] = f[nb:n]  # the features learn from these in `reflect`
        sensed = self.discretiser.code(s)
        chosen = self.distinctions.inputs
        if chosen:
            self._distinction_values[: len(chosen)] = x[chosen]
        situation = self._situation_of(sensed)
        table = self.situations
        if self.discretiser.observe(s, table.prototypes[situation], table.recalled):
            self.situations.widen(self.discretiser.size)
            self.reaction.widen(self.discretiser.size)
        if self.planner.retries and self.discretiser.any_graded:
            self.planner.retries = False  # graded sensors: situations lump states, not chance
        self._perceived = (s, sensed, situation)

    def decide(self, reward: float, sweep_first: bool = False) -> np.ndarray:
        """The second part: learns from the reward and chooses the action; returns it.

        Call `reflect` after it (the agent process does once the action is on its way).
        `sweep_first` (what `step` asks for) has the planner sweep before the choice instead
        of after it: the same values at less cost where nothing waits for the action
        (`Planner.plan`).

        Raises:
            ValueError: For a bad reward, or without a `perceive` first; the state is unchanged.
        """
        r = self._check_reward(reward)
        if self._perceived is None:
            raise ValueError("Agent.decide: perceive the step's sensors first")
        return self._decide(r, sweep_first)

    def _decide(self, r: float, sweep_first: bool) -> np.ndarray:
        """`decide` on a checked reward, after `perceive`."""
        assert self._perceived is not None
        _, sensed, situation = self._perceived
        new_pair = False
        if self._situation != NO_SITUATION and self._cause < self.model.n_causes:
            new_pair = self.model.count[self._situation, self._cause] == 0.0
            if not self.distinctions.full:
                self._watch_distinctions(r)
            self.model.record(self._situation, self._cause, r, situation)
        self.planner.observe(r, new_pair)
        q = self.planner.plan(self.model, self.situations.size, situation, sweep_first)
        acting = self.arbiter.step(r, self._new_situation)
        learning = self.params.reaction and self.arbiter.contested
        q_react = None
        if learning:
            if self.reaction.remembered:
                start = time.perf_counter()
                replayed = self.reaction.replay(self.discretiser.code)
                LOG.info(
                    "step %d: new situations keep coming, so reaction gets turns; it learned "
                    "from the %d steps it remembered in %.0f ms",
                    self.step_count,
                    replayed,
                    1e3 * (time.perf_counter() - start),
                )
            q_react = self.reaction.predict(sensed)
        deliberated = False
        if acting is Controller.REACTION:
            self.exploration.watch(r)
            mode, cause = Mode.DELIBERATE, self.reaction.choose(q_react, self.rng)
        else:
            mode, channel = self.exploration.draw(self.rng, r)
            cause = self.no_action if channel < 0 else channel
            if mode is Mode.DELIBERATE and self.params.deliberation:
                cause = self.deliberation.choose(q, self.rng, self.planner.settled)
                deliberated = True
        action = np.zeros(self.n_actions)
        if cause < self.no_action:
            action[cause] = 1.0
        self._decided = (r, cause, mode, q_react, deliberated)
        self._action = action
        return action.copy()

    def reflect(self) -> None:
        """The last part, once the action is chosen: what the step teaches, and its end.

        The feature creator learns from the step's inputs, attention and working memory
        follow the features, the planner sweeps, deliberation sets the next goals and reaction
        learns. None of it feeds the action just chosen (the choice reads the situation and the
        sensed code; the created features it holds as distinctions are the previous step's,
        already in the step's inputs), so the agent process runs it while the action travels,
        and attention draws its tie-breaking noise from a generator of its own
        (`attention_rng`), which leaves the choice's draws the same whenever this runs.
        Raises ValueError without a `decide` first.
        """
        if self._perceived is None or self._decided is None:
            raise ValueError("Agent.reflect: decide the step's action first")
        s, sensed, situation = self._perceived
        r, cause, mode, q_react, deliberated = self._decided
        f = self._activity
        n = self.features.n_inputs
        if self.features.step(self._inputs, f):
            for q in range(n, self.features.n_inputs):
                self.attention.set_level(q, int(self.features.grouper.level[q]))
        n = self.features.n_inputs
        self._attended = self.attention.attend(f, self.deliberation.goals, n, self.attention_rng)
        self.memory.update(self._attended, n)
        self.planner.sweep(self.model)
        if deliberated:
            self.deliberation.set_goals(
                self.model, situation, cause, self.situations.prototypes[:, : self.n_sensors]
            )
        if cause < self.no_action:
            self.memory.feed_back(self.n_sensors + cause)
        if q_react is not None:
            self.reaction.learn(r, q_react, cause)
        elif self.params.reaction:
            self.reaction.remember(s, r, cause)
        self._situation = situation
        self._cause = cause
        self._value = float(self.planner.value[situation])
        self._mode = mode
        self.step_count += 1
        self._perceived = self._decided = None

    def _watch_distinctions(self, r: float) -> None:
        """Sets the pending pair's reward against the created features of its step.

        Distinctions only see steps before this one; one chosen now splits situations from
        the next step on.
        """
        chosen = self.distinctions.record(self._situation, self._cause, r, self._features_then)
        if chosen is not None:
            self.situations.add_distinction()
            LOG.info(
                "step %d: created feature %d tells apart states the sensors alias (its activity "
                "predicts the reward of cause %d): the situations hold it from now on",
                self.step_count,
                chosen - self.n_base,
                self._cause,
            )

    def _situation_of(self, sensors: np.ndarray) -> int:
        """The situation of the sensed state, making room in a full table first."""
        if self.situations.full:
            self._forget_situations()
        situation, new = self.situations.match(sensors, self._distinction_values)
        self._new_situation = new
        if new:
            self.model.add_situation()
            self.planner.add_situation(situation)
        return situation

    def _forget_situations(self) -> None:
        """Keeps the most visited `clean_fraction` of a full situation table.

        The pending transition's situation is kept too; the model and planner renumber alike.
        """
        size = self.situations.size
        target = int(self.params.clean_fraction * size)
        order = np.argsort(-self.situations.visits[:size], kind="stable")
        keep = np.zeros(size, dtype=bool)
        keep[order[:target]] = True
        if self._situation != NO_SITUATION:
            keep[self._situation] = True
        kept = np.flatnonzero(keep)
        remap = np.full(size, -1, dtype=np.int64)
        remap[kept] = np.arange(kept.size)
        self.situations.keep(kept)
        self.model.keep_situations(remap)
        self.planner.keep_situations(kept)
        self.distinctions.keep_situations(kept)
        if self._situation != NO_SITUATION:
            self._situation = int(remap[self._situation])

    def _check_sensors(self, sensors: np.ndarray | Sequence[float]) -> np.ndarray:
        """Returns the sensors as float64, or raises ValueError saying what is wrong."""
        try:
            s = np.asarray(sensors, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"Agent.step: sensors must be numeric, got {sensors!r:.80}") from exc
        if s.shape != (self.n_sensors,):
            raise ValueError(
                f"Agent.step: expected {self.n_sensors} sensors (shape ({self.n_sensors},)), "
                f"got shape {s.shape}"
            )
        lo, hi = s[s.argmin()], s[s.argmax()]  # faster than min()/max(); NaN is found too
        if not (lo >= 0.0 and hi <= 1.0):
            bad = np.flatnonzero(~((s >= 0.0) & (s <= 1.0)))[:5]
            raise ValueError(
                f"Agent.step: sensors must be finite and lie in [0, 1]; bad values "
                f"{s[bad].tolist()} at index {bad.tolist()}"
            )
        return s

    @staticmethod
    def _check_reward(reward: float) -> float:
        """Returns the reward as a float, or raises ValueError saying what is wrong."""
        try:
            r = float(reward)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"Agent.step: reward must be a number, got {reward!r:.80}") from exc
        if not -1.0 <= r <= 1.0:
            raise ValueError(f"Agent.step: reward must be finite and lie in [-1, 1], got {r}")
        return r

    # --- stats --------------------------------------------------------------------------------

    def stats(self) -> dict[str, Any]:
        """Small per-step statistics for the bus and logs (plain ints, floats and lists)."""
        levels = self.features.stats()
        return {
            "step": self.step_count,
            **levels,
            "n_features": self.features.n_inputs - self.n_base,
            "situations": self.situations.size,
            "model_entries": self.model.size,
            "attended": self._attended,
            "mode": self._mode.name.lower(),
            "acting": self.arbiter.acting.name.lower(),
            "binned_sensors": int(self.discretiser.order.size),
            "cause": self._cause,
            "value": self._value,
            "backups": self.planner.backups,
            "working_memory_max": float(self.memory.vector.max()),
            "goal_max": float(self.deliberation.goals.max()),
            "action_max": float(self._action.max()),
        }

    # --- interface ------------------------------------------------------------------------------

    def check_interface(
        self,
        n_sensors: int,
        n_actions: int,
        sensor_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
        family: str | None = None,
    ) -> None:
        """Raises `InterfaceMismatch` listing every difference from the given interface.

        Names and family are compared only when both this agent and the caller give them.
        """
        expected = Interface(
            n_sensors,
            n_actions,
            None if sensor_names is None else tuple(sensor_names),
            None if action_names is None else tuple(action_names),
            family,
        )
        diffs = self.interface.differences(expected)
        if diffs:
            raise InterfaceMismatch("agent interface differs: " + "; ".join(diffs))

    # --- checkpoints ----------------------------------------------------------------------------

    def to_bytes(self) -> bytes:
        """The checkpoint as bytes (what `save` writes, and what travels over the bus)."""
        levels = self.features.stats()
        payload = {
            "format_version": ckpt.FORMAT_VERSION,
            "software_version": ckpt.software_version(),
            "interface": self.interface.to_dict(),
            "params": self.params.to_dict(),
            "step": self.step_count,
            "summary": {
                **levels,
                "situations": self.situations.size,
                "model_entries": self.model.size,
            },
            "rng": self.rng.bit_generator.state,
            "attention_rng": self.attention_rng.bit_generator.state,
            "state": {
                "grouper": self.features.grouper.state(),
                "feature_map": self.features.feature_map.state(),
                "situations": self.situations.state(),
                "distinctions": self.distinctions.state(self.situations.size),
                "model": self.model.state(),
                "planner": self.planner.state(self.situations.size),
                "discretiser": self.discretiser.state(),
                "reaction": self.reaction.state(),
                "arbiter": self.arbiter.state(),
                "memory": self.memory.vector,
                "goals": self.deliberation.goals,
                "inputs": self._inputs,
                "activity": self._activity,
                "situation": self._situation,
                "cause": self._cause,
                "value": self._value,
                "action": self._action,
                "attended": self._attended,
                "mode": int(self._mode),
                "chosen": self.deliberation.chosen,
                "exploration": self.exploration.state(),
            },
        }
        return ckpt.pack(payload)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes the checkpoint to `path` atomically (temp file, fsync, rename)."""
        ckpt.write_atomic(path, self.to_bytes())

    @classmethod
    def from_bytes(
        cls,
        data: bytes,
        expect_interface: Interface | Mapping[str, Any] | None = None,
        source: str = "checkpoint",
    ) -> Agent:
        """Restores an agent from checkpoint bytes.

        Args:
            data: Bytes from `to_bytes` or a checkpoint file.
            expect_interface: When given, refuse a checkpoint trained on a different interface.
            source: What to call the bytes in error messages.

        Raises:
            CheckpointError: For corrupt, truncated or unreadable bytes.
            InterfaceMismatch: When the interface differs from `expect_interface`.
        """
        payload = ckpt.unpack(data, source)
        try:
            interface = Interface.from_dict(payload["interface"])
            if expect_interface is not None:
                expected = (
                    expect_interface
                    if isinstance(expect_interface, Interface)
                    else Interface.from_dict(dict(expect_interface))
                )
                diffs = interface.differences(expected)
                if diffs:
                    raise InterfaceMismatch(
                        f"{source}: checkpoint was trained on another interface: "
                        + "; ".join(diffs)
                    )
            agent = cls.__new__(cls)
            agent.interface = interface
            agent.params = AgentParams.from_dict(payload["params"])
            agent.rng = np.random.default_rng()
            agent.rng.bit_generator.state = payload["rng"]
            agent.attention_rng = np.random.default_rng()  # fresh in checkpoints from before it
            if "attention_rng" in payload:
                agent.attention_rng.bit_generator.state = payload["attention_rng"]
            agent._build()
            agent._load_state(payload["state"])
            agent.step_count = int(payload["step"])
        except CheckpointError:
            raise
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise CheckpointError(f"{source}: checkpoint state is inconsistent ({exc!r})") from exc
        return agent

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        expect_interface: Interface | Mapping[str, Any] | None = None,
    ) -> Agent:
        """Restores an agent from a checkpoint file (see `from_bytes`)."""
        try:
            with open(path, "rb") as handle:
                data = handle.read()
        except OSError as exc:
            raise CheckpointError(f"{path}: cannot read checkpoint ({exc})") from exc
        return cls.from_bytes(data, expect_interface, source=str(path))

    def _load_state(self, state: dict[str, Any]) -> None:
        """Restores every part from a decoded checkpoint's `state` map."""
        self.features.grouper.load_state(state["grouper"])
        self.features.feature_map.load_state(state["feature_map"])
        for q in range(self.n_base, self.features.n_inputs):
            self.attention.set_level(q, int(self.features.grouper.level[q]))
        if "discretiser" in state:  # absent from checkpoints before the discretiser: none binned
            self.discretiser.load_state(state["discretiser"])
        self.situations.widen(self.discretiser.size)
        self.situations.load_state(state["situations"])
        if "distinctions" in state:  # absent from checkpoints before distinctions: none chosen yet
            self.distinctions.load_state(state["distinctions"])
        if len(self.distinctions.inputs) != self.situations.n_distinctions:
            raise CheckpointError(
                f"checkpoint has {len(self.distinctions.inputs)} distinctions, its situations "
                f"{self.situations.n_distinctions}"
            )
        self.reaction.widen(self.discretiser.size)
        if "reaction" in state:  # absent before reaction learned: its values start at 0
            self.reaction.load_state(state["reaction"])
        if "arbiter" in state:
            self.arbiter.load_state(state["arbiter"])
        self.model.load_state(state["model"])
        if self.model.n_situations != self.situations.size:
            raise CheckpointError(
                f"checkpoint model covers {self.model.n_situations} situations, the situation "
                f"table holds {self.situations.size}"
            )
        self.planner.load_state(state["planner"], self.situations.size)
        self.planner.retries = self.params.retry_scale > 0.0 and not self.discretiser.any_graded
        cap = self.features.capacity
        for name, target in (
            ("memory", self.memory.vector),
            ("goals", self.deliberation.goals),
            ("inputs", self._inputs),
            ("activity", self._activity),
        ):
            array = np.asarray(state[name], dtype=np.float64)
            if array.shape != (cap,):
                raise CheckpointError(f"checkpoint {name} has shape {array.shape}, expected {cap}")
            target[:] = array
        self._situation = int(state["situation"])
        self._cause = int(state["cause"])
        self._value = float(state["value"])
        self._action = np.asarray(state["action"], dtype=np.float64).copy()
        self._attended = int(state["attended"])
        self._mode = Mode(int(state["mode"]))
        self.deliberation.chosen = int(state["chosen"])
        if "exploration" in state:  # absent from checkpoints before restlessness: start calm
            self.exploration.load_state(state["exploration"])

    def __repr__(self) -> str:
        i = self.interface
        return (
            f"Agent(n_sensors={i.n_sensors}, n_actions={i.n_actions}, family={i.family!r}, "
            f"step={self.step_count}, features={self.features.n_inputs - self.n_base}, "
            f"situations={self.situations.size}, entries={self.model.size})"
        )

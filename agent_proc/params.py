"""The agent's parameters: one dataclass, each field with the paper's meaning.

Feature-creator defaults are the paper's (and the 2012 code's) constants. Reinforcement-learner
defaults are one set for every task of the suite (`becca bench suite`), measured in-process over
seeds; where a value differs from the 2012 one, the comment gives both.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["AgentParams"]


@dataclass(frozen=True)
class AgentParams:
    """Algorithm parameters; every field can be overridden as a keyword of `Agent(...)`."""

    # --- feature creator: grouping -------------------------------------------------------------
    new_group_threshold: float = 0.3
    """Co-activity a pair of inputs must pass to seed a new group (paper: 0.3)."""
    min_coactivity: float = 0.05
    """Mean co-activity with the group a candidate needs to join it (paper: 0.05)."""
    plasticity_rate: float = 1e-3
    """Rate at which co-activity plasticity recovers toward its maximum (paper: 1e-3)."""
    max_plasticity: float = 0.1
    """Largest learning rate of the co-activity estimate (paper: 0.1)."""
    group_discount: float = 0.5
    """Each group an input is already in scales its activity by exp(-discount) (paper: 0.5)."""
    max_group_size: int = 100
    """Most inputs one group may hold (2012 code: 100)."""
    max_features: int = 128
    """Budget of created features over all groups; grouping stops near it (2012 code: 700)."""
    # --- feature creator: features -------------------------------------------------------------
    new_feature_margin: float = 0.3
    """Angle, as a fraction of a right angle, beyond which an input makes a new feature (0.3)."""
    min_input_size: float = 0.2
    """Norm a group's input needs before it can make a new feature (paper: 0.2)."""
    # --- reinforcement learner: attention and working memory -----------------------------------
    level_salience: float = 0.8
    """Salience scale per feature level: a feature must be clearly more active than the general
    features it is built from to be attended (ours; the 2012 code breaks such ties by noise)."""
    salience_noise: float = 0.1
    """Scale of the uniform noise added to salience, so ties and near-ties vary (2012: 0.1)."""
    working_memory_decay: float = 0.4
    """Fraction of working memory lost per step in the leaky integration (2012: 0.4)."""
    working_memory_floor: float = 0.02
    """Working-memory values below this are dropped, keeping the vector sparse and fast."""
    # --- reinforcement learner: situations and the model ---------------------------------------
    context_match: float = 0.9
    """Angle similarity above which a sensed state is an already known situation, the model's
    context (2012: the same threshold, on working-memory contexts)."""
    max_situations: int = 16_384
    """Bound on known situations; past it the least visited are forgotten."""
    max_distinctions: int = 4
    """Created features the situation may come to hold beside the sensed state, each chosen
    where it predicts the reward the situation alone does not (`distinctions.py`); 0: none."""
    distinction_samples: int = 200
    """Surprises of a cause between two judgements of which created feature splits them."""
    distinction_split: float = 8.0
    """Standard errors apart that a created feature must split a cause's surprises, with it
    active and without, to become a distinction (`distinctions.py`)."""
    max_entries: int = 65_536
    """Bound on the model's cause-effect entries (situation, cause, effect); reaching it forgets
    the rarest (2012: 1e4 entries)."""
    clean_fraction: float = 0.75
    """A full table is cleaned down to this fraction of its bound, so there is room to learn."""
    # --- reinforcement learner: planning, deliberation and reaction ----------------------------
    discount: float = 0.99
    """Weight of each further step of a plan (the 2012 trace used 0.8 over 10 steps; planning
    over the model reaches the 12-20-step plans Taxi and CliffWalking need)."""
    known_count: int = 1
    """Times a cause must be tried in a situation before its estimate replaces optimism."""
    retry_scale: float = 0.1
    """In a situation visited N times where some cause has had several effects, a cause needs
    retry_scale * sqrt(N) tries (at least `known_count`) before its estimate replaces optimism
    (see `planner.py`); 0 turns retries off. They stop for good once a sensor is graded
    (`Planner.retries`): situations matched by angle then lump world states."""
    optimism_span: float = 100.0
    """Causes tried without a better reward turning up over which the hope for an unseen
    better reward fades (by exp(-tried / span)); see `planner.py`."""
    novelty_bonus: float = 0.0
    """Bonus per step for a cause tried n times in its situation, novelty_bonus / sqrt(n)."""
    scalar_bins: int = 16
    """Bins of equal width a graded sensor is split into once situations blur it (0: never).
    grid1d_cont and grid2d_cont, seeds 0-1: 12 bins +0.68 and +0.83, 16 +0.82 and +0.82, 24
    +0.88 and +0.81 (see `discretiser.py`)."""
    scalar_spread: float = 0.05
    """Root mean square difference from its situations' prototypes past which a graded sensor
    is binned (views of a camera stay within 0.011, raw positions spread 0.2-0.3)."""
    planning_budget: int = 4096
    """Cause-effect entries backed up per step; a larger model is swept over several steps."""
    idle_cause: bool = True
    """Whether not acting is one of the causes the agent chooses from. False for a world that
    acts by itself when no channel is on (the Gymnasium bridge draws a random push in CartPole,
    which has no no-op): such a cause only adds a noisy third option (CartPole over seeds 0-7:
    -0.0049 without it, -0.0055 with it). The agent's factory sets it from the interface."""
    deliberation: bool = True
    """Whether deliberative action selection runs (the paper runs both)."""
    tie_tolerance: float = 1e-3
    """Causes whose values lie this close to the best count as equally good (values are in
    reward units summed over the discounted future, so up to 1 / (1 - discount))."""
    tie_persistence: float = 20.0
    """Mean steps the agent keeps the same one of equally good causes before drawing another
    at random; see `deliberation.py`."""
    reaction: bool = True
    """Whether reactive action selection runs (the paper runs both; `arbiter.py` says which acts)."""
    reaction_rate: float = 0.03
    """Step of the feature values' Q(lambda), normalised by the active features (see
    `reaction.py` for 0.02, 0.03 and 0.05)."""
    reaction_trace: float = 0.4
    """Trace decay (lambda) of the feature values: how far back a reward's credit reaches; see
    `reaction.py` for why it is short."""
    arbiter_block: int = 1000
    """Steps of each turn of deliberation or reaction (`arbiter.py`)."""
    # --- exploration ---------------------------------------------------------------------------
    explore_probability: float = 0.0
    """Chance per step of one random action at full strength instead of deliberation (2012: 0.1;
    the planner's optimism explores where it pays, see `planner.py`)."""
    observe_probability: float = 0.0
    """Chance per step of acting not at all, only observing (2012: 0.5)."""
    restless_probability: float = 0.05
    """Chance per step, when fully dissatisfied, of starting to hold one random action for a
    while; see `exploration.py`."""
    restless_steps: float = 20.0
    """Mean steps a restless random action is held."""
    dissatisfaction_horizon: float = 1000.0
    """Time constant, in steps, of the running average reward that dissatisfaction compares
    with the worst reward seen."""

    def __post_init__(self) -> None:
        unit = {
            "new_group_threshold": self.new_group_threshold,
            "min_coactivity": self.min_coactivity,
            "plasticity_rate": self.plasticity_rate,
            "max_plasticity": self.max_plasticity,
            "new_feature_margin": self.new_feature_margin,
            "level_salience": self.level_salience,
            "working_memory_decay": self.working_memory_decay,
            "working_memory_floor": self.working_memory_floor,
            "context_match": self.context_match,
            "clean_fraction": self.clean_fraction,
            "discount": self.discount,
            "explore_probability": self.explore_probability,
            "observe_probability": self.observe_probability,
            "restless_probability": self.restless_probability,
            "reaction_rate": self.reaction_rate,
            "reaction_trace": self.reaction_trace,
        }
        for name, value in unit.items():
            if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
                raise ValueError(f"AgentParams.{name} must lie in [0, 1], got {value!r}")
        for name in (
            "group_discount",
            "min_input_size",
            "salience_noise",
            "novelty_bonus",
            "tie_tolerance",
            "scalar_spread",
            "retry_scale",
            "distinction_split",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"AgentParams.{name} must be finite and >= 0, got {value!r}")
        if not (isinstance(self.optimism_span, int | float) and self.optimism_span > 0.0):
            raise ValueError(f"AgentParams.optimism_span must be > 0, got {self.optimism_span!r}")
        for name in ("tie_persistence", "restless_steps", "dissatisfaction_horizon"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 1.0):
                raise ValueError(f"AgentParams.{name} must be finite and >= 1, got {value!r}")
        if self.discount >= 1.0:
            raise ValueError(f"AgentParams.discount must be below 1, got {self.discount!r}")
        for name, low in (
            ("max_group_size", 2),
            ("max_features", 0),
            ("max_situations", 16),
            ("max_distinctions", 0),
            ("distinction_samples", 1),
            ("max_entries", 16),
            ("known_count", 1),
            ("planning_budget", 16),
            ("scalar_bins", 0),
            ("arbiter_block", 1),
        ):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise ValueError(f"AgentParams.{name} must be an integer >= {low}, got {value!r}")
        chances = self.explore_probability + self.observe_probability + self.restless_probability
        if chances > 1.0:
            raise ValueError(
                "AgentParams.explore_probability + observe_probability + restless_probability "
                f"must not exceed 1, got {self.explore_probability} + "
                f"{self.observe_probability} + {self.restless_probability}"
            )

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> AgentParams:
        """Builds parameters from a mapping, naming any unknown key with the closest known one."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            hints = []
            for key in unknown:
                close = difflib.get_close_matches(key, known, n=1)
                hints.append(f"{key!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
            raise ValueError(f"unknown agent parameter(s): {', '.join(hints)}")
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (for checkpoints and logs)."""
        return dataclasses.asdict(self)

"""The Gymnasium bridge: any Gymnasium environment as the task `gym:<EnvId>` (spaces, known environments, oracles)."""

from .bridge import (
    GYM_PREFIX,
    GymDependencyMissing,
    GymEnvNotFound,
    GymPreprocess,
    GymReward,
    GymTaskSpec,
    GymWorld,
    check_env_id,
    gym_task_spec,
    make_gym_task,
)
from .known import KNOWN_ENVS, EnvDefaults, RewardScale, defaults_for, family_of
from .oracles import make_oracle, value_iteration_policy
from .spaces import (
    ACTION_LEVELS,
    ACTIVE_THRESHOLD,
    DEFAULT_BINS,
    RANDOM_ACTION,
    UNBOUNDED_FALLBACK,
    ActionMapping,
    ObsMapping,
    UnmappableSpace,
)

__all__ = [
    "ACTION_LEVELS",
    "ACTIVE_THRESHOLD",
    "DEFAULT_BINS",
    "GYM_PREFIX",
    "KNOWN_ENVS",
    "RANDOM_ACTION",
    "UNBOUNDED_FALLBACK",
    "ActionMapping",
    "EnvDefaults",
    "GymDependencyMissing",
    "GymEnvNotFound",
    "GymPreprocess",
    "GymReward",
    "GymTaskSpec",
    "GymWorld",
    "ObsMapping",
    "RewardScale",
    "UnmappableSpace",
    "check_env_id",
    "defaults_for",
    "family_of",
    "gym_task_spec",
    "make_gym_task",
    "make_oracle",
    "value_iteration_policy",
]

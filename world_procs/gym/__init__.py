"""The Gymnasium bridge: any Gymnasium environment as the task `gym:[MODULE:]EnvId[(args)]`.

The task ids (`task_id`), spaces, known environments, third-party packages and oracles.
"""

from .bridge import (
    GymArgsRefused,
    GymPreprocess,
    GymReward,
    GymTaskSpec,
    GymWorld,
    check_gym_task,
    gym_task_spec,
    make_gym_task,
)
from .known import KNOWN_ENVS, EnvDefaults, RewardScale, defaults_for, family_of
from .oracles import make_oracle, value_iteration_policy
from .spaces import (
    ACTION_LEVELS,
    ACTIVE_THRESHOLD,
    DEFAULT_BINS,
    IMAGE_KEY,
    RANDOM_ACTION,
    UNBOUNDED_FALLBACK,
    ActionMapping,
    ObsMapping,
    UnmappableSpace,
    is_image,
)
from .task_id import (
    GYM_PREFIX,
    BadEnvArg,
    GymDependencyMissing,
    GymEnvNotFound,
    GymId,
    GymModuleNotFound,
    check_env_id,
    parse_env_arg,
    parse_task,
    with_env_args,
)
from .third_party import ENV_PACKAGES, EnvHints, EnvPackage, env_hints

__all__ = [
    "ACTION_LEVELS",
    "ACTIVE_THRESHOLD",
    "DEFAULT_BINS",
    "ENV_PACKAGES",
    "GYM_PREFIX",
    "IMAGE_KEY",
    "KNOWN_ENVS",
    "RANDOM_ACTION",
    "UNBOUNDED_FALLBACK",
    "ActionMapping",
    "BadEnvArg",
    "EnvDefaults",
    "EnvHints",
    "EnvPackage",
    "GymArgsRefused",
    "GymDependencyMissing",
    "GymEnvNotFound",
    "GymId",
    "GymModuleNotFound",
    "GymPreprocess",
    "GymReward",
    "GymTaskSpec",
    "GymWorld",
    "ObsMapping",
    "RewardScale",
    "UnmappableSpace",
    "check_env_id",
    "check_gym_task",
    "defaults_for",
    "env_hints",
    "family_of",
    "gym_task_spec",
    "is_image",
    "make_gym_task",
    "make_oracle",
    "parse_env_arg",
    "parse_task",
    "value_iteration_policy",
    "with_env_args",
]

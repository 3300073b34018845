"""What the bridge knows about particular Gymnasium environments: reward scales, ranges, names.

`KNOWN_ENVS` is keyed by the environment's family (its id without namespace or version); an
environment not in it is bridged with `EnvDefaults()`: the raw reward clipped to [-1, 1], the
space's own bounds, generic names and no oracle.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["EVENTS", "KNOWN_ENVS", "EnvDefaults", "RewardScale", "defaults_for", "family_of"]


@dataclass(frozen=True)
class RewardScale:
    """Maps a raw Gymnasium reward into [-1, 1]: clip(scale * r + offset + terminated_bonus * t)."""

    scale: float = 1.0
    """Factor on the raw reward."""
    offset: float = 0.0
    """Added to every step's reward (e.g. -1 turns CartPole's +1 per step into 0)."""
    terminated_bonus: float = 0.0
    """Added on a terminating step (not a truncated one): a goal's prize or a failure's cost."""

    def __call__(self, reward: float, terminated: bool) -> float:
        """The mapped reward."""
        value = self.scale * reward + self.offset + (self.terminated_bonus if terminated else 0.0)
        return float(np.clip(value, -1.0, 1.0))


@dataclass(frozen=True)
class EnvDefaults:
    """What the bridge knows about one environment family (ids without namespace or version)."""

    reward: RewardScale = RewardScale()
    """Reward mapping into [-1, 1]."""
    obs_bounds: tuple[tuple[float, float], ...] | None = None
    """Binning range of each Box observation element (replaces the space's bounds)."""
    obs_names: tuple[str, ...] | None = None
    """Names of the Box observation elements (for sensor names)."""
    action_names: tuple[str, ...] | None = None
    """Names of the discrete actions."""
    default_action: int | None = 0
    """Discrete action taken when no channel is active (the no-op where there is one); None:
    a uniformly random action drawn from the world's seeded generator, for environments with
    no no-op, where any fixed action would bias the run."""
    oracle: str | None = None
    """Oracle kind (`oracles.make_oracle`): `value_iteration`, `blackjack`, `cartpole`,
    `mountaincar`, `mountaincar_continuous`, `acrobot` or `pendulum` (None: no oracle)."""
    events: str = "episodes"
    """Which events the reward calculator counts: a key of `EVENTS`."""
    state_attrs: tuple[str, ...] | None = None
    """The attributes of the unwrapped environment that hold all of its changing state besides
    its `np_random` (read from its source), so a world process can snapshot it; None: not known,
    a restarted world replays every command from the seed instead."""


PENDULUM_UPRIGHT_COST = 0.1
"""A Pendulum step costs less than this (-reward) only within 18 degrees of upright
(theta^2 < 0.1) and slower than 1 rad/s (0.1 omega^2 < 0.1): a step a person sees balanced."""

EventRule = Callable[[float, bool, bool], tuple[bool, ...]]
"""(raw reward, terminated, truncated) of a step -> which of its events happened."""

EVENTS: dict[str, tuple[tuple[str, ...], EventRule]] = {
    "frozenlake": (("goals", "holes"), lambda r, term, trunc: (term and r > 0, term and r <= 0)),
    "taxi": (("deliveries", "illegal_moves"), lambda r, term, trunc: (r == 20.0, r == -10.0)),
    "cliffwalking": (("goals", "falls"), lambda r, term, trunc: (term, r == -100.0)),
    "cartpole": (("falls",), lambda r, term, trunc: (term,)),
    "mountaincar": (("flags",), lambda r, term, trunc: (term,)),
    "acrobot": (("goals",), lambda r, term, trunc: (term,)),
    "pendulum": (("upright",), lambda r, term, trunc: (r > -PENDULUM_UPRIGHT_COST,)),
    "blackjack": (
        ("wins", "losses", "draws"),
        lambda r, term, trunc: (term and r > 0, term and r < 0, term and r == 0),
    ),
    "episodes": (("episodes",), lambda r, term, trunc: (term or trunc,)),
}
"""Each environment family's events, what a person counts to see whether the task is done:
FrozenLake's goals and holes, Taxi's deliveries (+20) and illegal pickups or drop-offs (-10),
CliffWalking's goals and falls off the cliff (-100), CartPole's falls, MountainCar's (and
MountainCarContinuous's) flags, Acrobot's goals (the tip above the line), Pendulum's steps spent
upright, Blackjack's hands won, lost and drawn; any other environment counts its finished
episodes."""


_TOY_TEXT = ("s", "lastaction")
"""The changing state of FrozenLake and CliffWalking: the cell and the last action."""
_STATE = ("state",)
"""The changing state of Acrobot and the mountain cars: the `state` vector their `step` reads."""

KNOWN_ENVS: dict[str, EnvDefaults] = {
    "FrozenLake": EnvDefaults(
        RewardScale(2.0, 0.0, -1.0),
        action_names=("left", "down", "right", "up"),
        oracle="value_iteration",
        events="frozenlake",
        state_attrs=_TOY_TEXT,
    ),
    "FrozenLake8x8": EnvDefaults(
        RewardScale(2.0, 0.0, -1.0),
        action_names=("left", "down", "right", "up"),
        oracle="value_iteration",
        events="frozenlake",
        state_attrs=_TOY_TEXT,
    ),
    "Taxi": EnvDefaults(
        RewardScale(0.05),
        action_names=("south", "north", "east", "west", "pickup", "dropoff"),
        oracle="value_iteration",
        events="taxi",
        state_attrs=("s", "lastaction", "taxi_orientation", "fickle_step"),
    ),
    "CliffWalking": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        action_names=("up", "right", "down", "left"),
        oracle="value_iteration",
        events="cliffwalking",
        state_attrs=_TOY_TEXT,
    ),
    "CliffWalkingSlippery": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        action_names=("up", "right", "down", "left"),
        oracle="value_iteration",
        events="cliffwalking",
        state_attrs=_TOY_TEXT,
    ),
    # Velocities are unbounded in the space; these ranges cover what a balancing run visits.
    # The position and angle ranges are where the episode terminates (2.4 m, 12 degrees).
    "CartPole": EnvDefaults(
        RewardScale(1.0, -1.0, -1.0),
        obs_bounds=((-2.4, 2.4), (-2.0, 2.0), (-0.21, 0.21), (-2.0, 2.0)),
        obs_names=("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"),
        action_names=("push_left", "push_right"),
        default_action=None,
        oracle="cartpole",
        events="cartpole",
        state_attrs=("state", "steps_beyond_terminated"),
    ),
    "MountainCar": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        obs_names=("position", "velocity"),
        action_names=("push_left", "no_push", "push_right"),
        default_action=1,
        oracle="mountaincar",
        events="mountaincar",
        state_attrs=_STATE,
    ),
    "Acrobot": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        obs_names=("cos1", "sin1", "cos2", "sin2", "omega1", "omega2"),
        action_names=("torque_neg", "torque_zero", "torque_pos"),
        default_action=1,
        oracle="acrobot",
        events="acrobot",
        state_attrs=_STATE,
    ),
    "MountainCarContinuous": EnvDefaults(
        RewardScale(0.01),
        obs_names=("position", "velocity"),
        oracle="mountaincar_continuous",
        events="mountaincar",
        state_attrs=_STATE,
    ),
    "Pendulum": EnvDefaults(
        RewardScale(1.0 / 16.2736044),
        obs_names=("cos_theta", "sin_theta", "omega"),
        oracle="pendulum",
        events="pendulum",
        state_attrs=("state", "last_u"),  # last_u: the torque drawn (rendering only)
    ),
    # The cards in each hand, and the suit and face drawn for the dealer's card (rendering only).
    "Blackjack": EnvDefaults(
        RewardScale(1.0),
        action_names=("stick", "hit"),
        oracle="blackjack",
        events="blackjack",
        state_attrs=("player", "dealer", "dealer_top_card_suit", "dealer_top_card_value_str"),
    ),
}
"""Per-family defaults, keyed by the id without namespace and version (`CartPole-v1` → CartPole)."""

_UNKNOWN = EnvDefaults()


def family_of(env_id: str) -> str:
    """`ns/Name-v3` → `Name`: the key of `KNOWN_ENVS`."""
    return re.sub(r"-v\d+$", "", env_id.rsplit("/", 1)[-1])


def defaults_for(env_id: str) -> EnvDefaults:
    """The known defaults of `env_id`'s family, or the generic ones."""
    return KNOWN_ENVS.get(family_of(env_id), _UNKNOWN)

"""What the bridge knows of third-party environment packages: their extras, and MiniGrid's view.

`ENV_PACKAGES` lists the environment packages becca has an extra for (`uv sync --extra NAME`),
so an error for a missing one says how to install it. `env_hints` reads, from a made
environment, what its spaces alone do not say: MiniGrid's 7x7x3 `image` is no photograph but a
grid of cells, each an (object, colour, state) triple of category indices (MiniGrid's
`OBJECT_TO_IDX`, `COLOR_TO_IDX`, `STATE_TO_IDX`), so each channel is one-hot over its
categories; its actions are named by its `Actions` enum, and `done` does nothing, the no-op.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "ENV_PACKAGES",
    "EnvHints",
    "EnvPackage",
    "env_hints",
    "package_for_id",
    "package_for_module",
]


@dataclass(frozen=True)
class EnvPackage:
    """An environment package that becca installs as an extra."""

    name: str
    """The extra: `uv sync --extra NAME`, `uv run --extra NAME ...`."""
    pip: str
    """The package on PyPI, as the extra pins it."""
    module: str | None = None
    """The module a `gym:MODULE:ENV_ID` task imports (None: Gymnasium's own environments)."""
    ids: tuple[str, ...] = ()
    """Prefixes of the environment ids it provides."""

    @property
    def hint(self) -> str:
        """How to install it."""
        return f"becca's extra {self.name} installs it: uv sync --extra {self.name}, or pip install {self.pip}"


ENV_PACKAGES = (
    EnvPackage("minigrid", "minigrid==3.3.0", "minigrid", ("MiniGrid-", "BabyAI-")),
    EnvPackage("box2d", "box2d==2.3.10", None, ("LunarLander", "BipedalWalker", "CarRacing")),
    EnvPackage(
        "robotics",
        "gymnasium-robotics==1.4.2",
        "gymnasium_robotics",
        ("PointMaze_", "AntMaze_", "AdroitHand", "Fetch", "HandManipulate", "HandReach", "Franka"),
    ),
    EnvPackage("atari", "ale-py==0.12.1", "ale_py", ("ALE/",)),
)
"""The environment packages of `[project.optional-dependencies]` (pyproject.toml)."""


def package_for_module(module: str) -> EnvPackage | None:
    """The package whose module `module` is (or lies in), if becca has an extra for it."""
    root = module.split(".")[0]
    return next((p for p in ENV_PACKAGES if p.module == root), None)


def package_for_id(env_id: str) -> EnvPackage | None:
    """The package that provides environment `env_id`, if becca has an extra for it."""
    return next((p for p in ENV_PACKAGES if env_id.startswith(p.ids)), None)


MINIGRID_CHANNELS = ("object", "colour", "state")
"""What each of the three values of a MiniGrid cell is."""


@dataclass(frozen=True)
class EnvHints:
    """What a made environment says about itself beyond its spaces."""

    categories: dict[str, tuple[tuple[str, ...], ...]] = field(default_factory=dict)
    """Observation parts (Dict keys) whose Box holds category indices: the names of each
    channel (last axis) and of its categories, in index order."""
    channels: tuple[str, ...] = ()
    """Names of those channels, e.g. object, colour, state."""
    action_names: tuple[str, ...] | None = None
    """Names of the discrete actions."""
    default_action: int | None = None
    """The action that does nothing, where the environment has one."""


def env_hints(env: Any) -> EnvHints:
    """The hints for a made environment: MiniGrid's symbolic view and actions, else none."""
    unwrapped = env.unwrapped
    if not type(unwrapped).__module__.startswith("minigrid."):
        return EnvHints()
    from gymnasium import spaces
    from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX, STATE_TO_IDX

    def in_order(table: dict[str, int]) -> tuple[str, ...]:
        return tuple(sorted(table, key=table.__getitem__))

    categories = {}
    space = env.observation_space
    image = space.spaces.get("image") if isinstance(space, spaces.Dict) else None
    view = unwrapped.agent_view_size
    symbolic = {(view, view, 3), (unwrapped.width, unwrapped.height, 3)}
    if isinstance(image, spaces.Box) and image.shape in symbolic:  # not a wrapper's pixels
        categories["image"] = tuple(
            in_order(t) for t in (OBJECT_TO_IDX, COLOR_TO_IDX, STATE_TO_IDX)
        )
    actions = list(unwrapped.actions)
    n = getattr(env.action_space, "n", None)
    named = n == len(actions)
    return EnvHints(
        categories,
        MINIGRID_CHANNELS,
        tuple(a.name for a in actions) if named else None,
        int(unwrapped.actions.done) if named else None,
    )

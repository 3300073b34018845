"""`becca render TASK`: a short GIF of an episode of a MuJoCo world, for the README.

The world is stepped in-process by its oracle or by the random agent (through the one loop,
`world_procs.inprocess.rollout`); each agent step adds one
frame from the world's `view_camera` (or MuJoCo's free camera, which frames the whole model,
when it has none). A camera world's own frame (its `image` observation, what the agent sees)
is drawn beside it, scaled up. The reward is written in the corner. Pillow writes the GIF
with one shared palette per frame and each frame's duration `1 / fps`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tyro

from schemas.errors import BeccaError

__all__ = ["POLICIES", "NotRenderable", "Render", "render_gif"]

POLICIES = ("oracle", "random")
"""Who acts in the episode: the task's rule-knowing oracle, or the chance baseline."""
TEXT_COLOUR = (255, 255, 0)
"""The caption's colour: yellow reads on the light and dark scenes alike."""


class NotRenderable(BeccaError, ValueError):
    """The episode cannot be drawn: not a MuJoCo world, no oracle to act, or no steps."""


@dataclass
class Render:
    """Render an episode of a MuJoCo world to a GIF (oracle or random policy), for the README.

    See launch/bench/render.py.
    """

    task: tyro.conf.Positional[str]
    """Registered MuJoCo task to render."""
    out: Path
    """The GIF to write, e.g. docs/arm3d.gif."""
    steps: int = 60
    """Agent steps, one frame each."""
    policy: Literal["oracle", "random"] = "oracle"
    """Who acts: the task's oracle or the random agent."""
    seed: int = 0
    """Seed of the world (and the random agent)."""
    size: int = 200
    """Side of the view, pixels (a camera world's own frame is drawn beside it)."""
    fps: float = 5.0
    """Frames per second of the GIF."""

    def main(self) -> int:
        """Writes the GIF and prints what it wrote; returns the exit code."""
        result = render_gif(
            self.task, self.out, self.steps, self.policy, self.seed, self.size, self.fps
        )
        print(json.dumps(result))
        return 0


def _actor(task: Any, policy: str, seed: int) -> dict[str, Any]:
    """The loop's `agent=` or `act=` for `policy` on `task`."""
    if policy == "oracle":
        from world_procs.inprocess import oracle_policy

        if task.oracle is None:
            raise NotRenderable(f"task {task.name!r} has no oracle; use --policy random")
        return {"act": oracle_policy(task.oracle)}
    if policy == "random":
        from agent_proc.agents import make_agent

        return {"agent": make_agent("random", task.interface(), seed=seed)}
    raise NotRenderable(f"policy must be one of {POLICIES}, got {policy!r}")


def _frame(view: Any, obs: dict, caption: str) -> Any:
    """One GIF frame: the view, the world's own camera frame beside it, and the caption."""
    from PIL import Image, ImageDraw

    picture = Image.fromarray(view)
    if "image" in obs:
        eye = Image.fromarray(obs["image"]).resize(picture.size, Image.Resampling.NEAREST)
        both = Image.new("RGB", (picture.width * 2, picture.height))
        both.paste(picture, (0, 0))
        both.paste(eye, (picture.width, 0))
        picture = both
    ImageDraw.Draw(picture).text((4, 2), caption, fill=TEXT_COLOUR)
    return picture


def render_gif(
    task_name: str,
    out: Path,
    steps: int = 60,
    policy: str = "oracle",
    seed: int = 0,
    size: int = 200,
    fps: float = 5.0,
) -> dict[str, Any]:
    """Runs one episode of `task_name` and writes it as a GIF to `out`.

    Args:
        task_name: A registered MuJoCo task (its world has `physics.model` and `physics.data`).
        out: The GIF's path (its folder is created).
        steps: Agent steps, one frame each.
        policy: oracle or random.
        seed: Seed of the world (and of the random agent).
        size: Side of the view, pixels.
        fps: Frames per second of the GIF.

    Returns:
        {"gif", "frames", "bytes", "mean_reward"}.

    Raises:
        NotRenderable: The task is not a MuJoCo world, has no oracle for `policy`, or `steps` < 1.
    """
    import numpy as np
    from PIL import Image

    from world_procs.inprocess import Step, rollout
    from world_procs.mujoco.camera import Camera
    from world_procs.registry import make

    if steps < 1:
        raise NotRenderable(f"render_gif: steps must be >= 1, got {steps}")
    frames: list[Image.Image] = []
    with make(task_name) as task:
        world = task.world
        physics = getattr(world, "physics", None)
        if physics is None or not hasattr(physics, "model"):
            raise NotRenderable(f"task {task_name!r} is not a MuJoCo world: nothing to render")
        actor = _actor(task, policy, seed)
        with Camera(physics.model, getattr(world, "view_camera", None), size, size) as view:

            def frame(s: Step) -> None:
                caption = f"{task_name} {policy}  step {s.k}  reward {s.reward:+.2f}"
                frames.append(_frame(view.render(physics.data), s.obs, caption))

            rewards = rollout(task, steps, seed, on_step=frame, **actor)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(
        out,
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 / fps),
        loop=0,
        optimize=True,
    )
    return {
        "gif": str(out),
        "frames": len(frames),
        "bytes": out.stat().st_size,
        "mean_reward": float(np.mean(rewards)),
    }

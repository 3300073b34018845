"""The trainer's reward source: clicks (from the page or a script) added to the world's reward.

`TrainerSource` is what the reward stage asks for each step's reward; `TrainerView` is the
snapshot of the run the page shows, shared between the bus thread and the web server.
"""

from __future__ import annotations

import base64
import collections
import io
import logging
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from .clicks import ClickQueue, HumanSignal
from .script import Script

__all__ = ["TrainerSource", "TrainerView"]

log = logging.getLogger("reward")

RECENT_SHOWN = 100
"""Rewards in the page's plot."""
CLICKS_SHOWN = 8
"""Applied clicks in the page's list."""
OBS_SHOWN_MAX = 16
"""Largest observation array shown by value; bigger ones (images) are shown by shape."""


def _frame(obs: dict[str, np.ndarray]) -> np.ndarray | None:
    """The first camera-frame-like array: uint8, gray (H, W) or RGB (H, W, 3)."""
    for a in obs.values():
        if a.dtype == np.uint8 and (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)):
            return a
    return None


def png_data_url(frame: np.ndarray) -> str:
    """A frame as a `data:image/png;base64,...` URL the page can show as is."""
    from PIL import Image  # matplotlib's own dependency: no extra package

    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def _shown(obs: dict[str, np.ndarray]) -> dict[str, Any]:
    return {
        name: [round(float(v), 4) for v in a.ravel()]
        if a.size <= OBS_SHOWN_MAX
        else f"{a.dtype}{list(a.shape)}"
        for name, a in obs.items()
    }


class TrainerView:
    """What the page shows, updated by the reward stage and read by every open page."""

    def __init__(self, task: str, period_s: float, world_reward: bool) -> None:
        self._lock = threading.Lock()
        self._version = 0
        self._recent: collections.deque[float] = collections.deque(maxlen=RECENT_SHOWN)
        self._state: dict[str, Any] = {
            "type": "state",
            "task": task,
            "period_s": period_s,
            "world_reward": world_reward,
            "step": None,
            "obs": {},
            "reward_step": None,
            "reward": None,
            "human": None,
            "world": None,
            "recent": [],
            "clicks": [],
            "counts": {},
            "rejected": {},
            "frame": None,
        }
        self._frame: np.ndarray | None = None
        self._frame_version = -1

    def update(self, frame: np.ndarray | None = None, **fields: Any) -> None:
        """Replaces fields (and the camera frame); the new version makes pages send the state."""
        with self._lock:
            if "reward" in fields:
                self._recent.append(fields["reward"])
                fields["recent"] = list(self._recent)
            self._state.update(fields)
            if frame is not None:
                self._frame, self._frame_version = frame, -1
            self._version += 1

    def snapshot(self) -> tuple[int, dict[str, Any]]:
        """The version and a copy of the state; the frame is encoded only when a page asks."""
        with self._lock:
            if self._frame is not None and self._frame_version < 0:
                self._state["frame"] = png_data_url(self._frame)
                self._frame_version = self._version
            return self._version, dict(self._state)


class TrainerSource:
    """The reward stage's extra source: the clicks of this step, fading, plus the world's reward.

    Args:
        queue: Clicks from the page, waiting for the next step.
        view: The page's snapshot, updated on every observation and reward.
        script: A scripted trainer whose clicks join the page's (not rate-limited).
        world_reward: Add the world's own reward; False: the trainer's clicks are all there is.
        run_steps: The run's length once it has started (0 before), for the last-quarter tally
            of the script's rule.
    """

    def __init__(
        self,
        queue: ClickQueue,
        view: TrainerView,
        script: Script | None = None,
        world_reward: bool = True,
        run_steps: Callable[[], int] = lambda: 0,
    ) -> None:
        self.queue = queue
        self.view = view
        self.script = script
        self.world_reward = world_reward
        self.run_steps = run_steps
        self.human = HumanSignal()
        self.rule_quarter = [0, 0]
        """Steps of the run's last quarter on which the script's rule held, and steps counted."""

    def observe(self, step: int, obs: dict[str, np.ndarray]) -> None:
        """Shows obs(step) on the page while its reward is held."""
        self.view.update(_frame(obs), step=step, obs=_shown(obs))

    def reward(self, step: int, obs: dict[str, np.ndarray], world: float | None) -> float:
        """Applies the waiting clicks at `step`; the trainer's reward plus the world's, clipped."""
        if self.script is not None:
            for action in self.script.actions(step, obs):
                self.queue.submit(action, "script", limited=False)
            self._tally_rule(step, obs)
        clicks = self.queue.drain()
        for c in clicks:
            if c.source != "script":
                log.info("click %s from %s applied at step %d", c.action, c.source, step)
        human = self.human.step(step, clicks)
        base = world if self.world_reward and world is not None else 0.0
        value = min(1.0, max(-1.0, base + human))
        self.view.update(
            reward_step=step,
            reward=value,
            human=human,
            world=world if self.world_reward else None,
            clicks=[
                {"action": c.action, "step": c.step, "source": c.source}
                for c in list(self.human.applied)[-CLICKS_SHOWN:]
            ],
            counts=dict(self.human.counts),
            rejected=dict(self.queue.rejected),
        )
        return value

    def _tally_rule(self, step: int, obs: dict[str, np.ndarray]) -> None:
        steps = self.run_steps()
        if self.script is None or self.script.rule is None or not steps:
            return
        if step >= steps - max(1, steps // 4):
            self.rule_quarter[0] += self.script.rule.holds(obs)
            self.rule_quarter[1] += 1

    def stats(self) -> dict[str, Any]:
        """The trainer's numbers for the run's stats.

        Clicks applied and refused, by kind, and the fraction of the last quarter's steps on
        which the script's rule held (how well the shaping took).
        """
        held, counted = self.rule_quarter
        return {
            "trainer_clicks": dict(self.human.counts),
            "trainer_rejected_clicks": dict(self.queue.rejected),
            "trainer_rule_held_last_quarter": held / counted if counted else None,
        }
